"""A fresh clone stands alone: no file of the project refers to the folder
that sits beside the developers' checkout (the parent folder's shared
material), which a user's clone does not have. Everything the project needs
lives in data/ with its licence.
"""

import os
import re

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


def test_no_file_refers_to_a_folder_outside_the_project(source_dir):
    found = offending_lines(source_dir)
    assert found == [], "files that refer to a folder outside the project:\n" + "\n".join(
        f"{path}:{number}: {line}" for path, number, line in found)
