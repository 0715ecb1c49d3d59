#!/usr/bin/python3
"""A fresh clone stands alone: no file of the project refers to the folder
that sits beside the developers' checkout (the parent folder's shared
material), which a user's clone does not have. Everything the project needs
lives in data/ with its licence.

  test_standalone.py --source .
"""

import argparse
import os
import re
import sys

# Spelled in two parts so that this file does not match itself.
FORBIDDEN = re.compile(re.escape("../" + "shared") + r"\b")
SKIPPED_DIRS = {".git", "__pycache__"}


def offending_lines(source):
    """(path, line number, line) of every reference, in the source tree's text files."""
    found = []
    for folder, dirs, files in os.walk(source):
        # Build folders (build, build-*) and outputs are not the project's files.
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED_DIRS and not d.startswith("build")
                         and not (folder == source and d == "out"))
        for name in sorted(files):
            path = os.path.join(folder, name)
            try:
                with open(path, encoding="utf-8") as stream:
                    lines = stream.read().splitlines()
            except (UnicodeDecodeError, OSError):
                continue  # binary data: images, meshes
            for number, line in enumerate(lines, start=1):
                if FORBIDDEN.search(line):
                    found.append((os.path.relpath(path, source), number, line.strip()))
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", required=True, help="the project's source folder")
    args = parser.parse_args()
    found = offending_lines(os.path.abspath(args.source))
    for path, number, line in found:
        print(f"FAIL {path}:{number}: refers to a folder outside the project: {line}")
    print(f"{len(found)} references to folders outside the project")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
