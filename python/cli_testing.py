"""What the command-line test suites share: a scratch folder per run, kept
only when something failed, and unittest's verdict as an exit status (a run
of no tests fails too)."""

import os
import shutil
import sys
import tempfile
import unittest


def make_work_dir(tmp):
    """A fresh folder under `tmp` for this run's files."""
    os.makedirs(tmp, exist_ok=True)
    return tempfile.mkdtemp(prefix="run-", dir=os.path.abspath(tmp))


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
