"""What the command-line test suites share: a scratch folder per run, kept
only when something failed, unittest's verdict as an exit status (a run of
no tests fails too), and small helpers for files and processes."""

import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import unittest

import mimic_csv


WORK = None  # this run's folder, set by make_work_dir()


def make_work_dir(tmp):
    """A fresh folder under `tmp` for this run's files."""
    global WORK
    os.makedirs(tmp, exist_ok=True)
    WORK = tempfile.mkdtemp(prefix="run-", dir=os.path.abspath(tmp))
    return WORK


class CaseFiles:
    """A TestCase mixin: a folder per test under WORK, and files written into it."""

    def case_dir(self):
        folder = os.path.join(WORK, self.id().rsplit(".", 1)[-1])
        os.makedirs(folder, exist_ok=True)
        return folder

    def write(self, name, text):
        path = os.path.join(self.case_dir(), name)
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(text)
        return path


def run_unittests(work, unittest_args):
    """Runs the calling module's tests; 0 when all passed, else 1."""
    result = unittest.main(module="__main__", argv=[sys.argv[0]] + unittest_args,
                           exit=False).result
    ok = result.wasSuccessful() and result.testsRun > 0
    if ok:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"test files kept in {work}", file=sys.stderr)
    return 0 if ok else 1


def assert_complete_csvs(case, out, names):
    """Asserts (with TestCase `case`) that every CSV file `names` in folder `out`
    ends with a newline, has the header's column count on every row and reads
    back under its schema, every joint or link in every frame; returns
    file name -> its sorted frame numbers."""
    frames = {}
    for name in names:
        path = os.path.join(out, name)
        text = read_text(path)
        case.assertTrue(text.endswith("\n"), f"{name} ends in a partial line")
        lines = text.splitlines()
        columns = lines[0].count(",")
        for number, line in enumerate(lines[1:], start=2):
            case.assertEqual(line.count(","), columns, f"{name}: line {number}: {line!r}")
        schema = mimic_csv.SCHEMAS[name]
        table = (mimic_csv.read_stats(path) if schema is mimic_csv.STATS
                 else mimic_csv.read_csv(path, schema))
        if schema.key is not None:
            mimic_csv.per_key_rows(table)  # every joint or link in every frame
        frames[name] = sorted(set(table.frames.tolist()))
    return frames


def evaluate_means(evaluate_py, out, truth, *options, timeout=120):
    """Runs evaluate.py on tracker output OUT against sequence TRUTH with OPTIONS
    (limits); returns (the finished process, joint -> mean error in mm read from
    its --csv table, empty when it wrote none)."""
    table = os.path.join(out, "errors.csv")
    result = subprocess.run([sys.executable, evaluate_py, out, "--truth", truth, "--csv", table,
                             *map(str, options)], capture_output=True, text=True, timeout=timeout)
    means = {}
    if os.path.exists(table):
        for line in read_text(table).splitlines()[1:]:
            cells = line.split(",")
            means[cells[0]] = float(cells[2])
    return result, means


def output(result):
    """A finished process's output, for assertion messages."""
    return f"\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"


def replace_once(text, pattern, replacement):
    """`text` with the one match of regex `pattern` replaced; fails loudly when the
    data files changed so that the alteration no longer applies."""
    new_text, count = re.subn(pattern, replacement, text, flags=re.MULTILINE)
    if count != 1:
        raise AssertionError(f"pattern {pattern!r} matched {count} times, expected once")
    return new_text


def read_text(path):
    with open(path, encoding="utf-8") as stream:
        return stream.read()


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    with open(path, "rb") as stream:
        head = stream.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise AssertionError(f"{path}: not a PNG file")
    return struct.unpack(">II", head[16:24])


def start_xvfb():
    """Starts Xvfb on a free display; returns (process, ":N")."""
    for number in range(90, 200):
        if os.path.exists(f"/tmp/.X{number}-lock") or os.path.exists(f"/tmp/.X11-unix/X{number}"):
            continue
        process = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "1280x1024x24", "-noreset",
                                    "-nolisten", "tcp"], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        start = time.monotonic()
        while time.monotonic() - start < 10 and process.poll() is None:
            if os.path.exists(f"/tmp/.X11-unix/X{number}"):
                return process, f":{number}"
            time.sleep(0.05)
        process.kill()
        process.wait()
    raise RuntimeError("could not start Xvfb on any display :90-:199")
