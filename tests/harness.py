"""What the pytest suites share besides conftest.py's fixtures: running a
command, the assertions on its exit status and messages that every command
owes its users, and small helpers for the files the tests alter and check."""

import contextlib
import os
import re
import subprocess
import sys

from mimic_analysis import csv_files

TIMEOUT_S = 120  # for one command of a test; the slowest take a few seconds


def run(*command, timeout=TIMEOUT_S, **options):
    """Runs COMMAND (any values, made strings), capturing its text output."""
    return subprocess.run([str(part) for part in command], capture_output=True, text=True,
                          timeout=timeout, **options)


def output(result):
    """A finished process's output, for assertion messages."""
    return f"\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"


def assert_one_line_error(result, program, *fragments, code=1):
    """Exit CODE and a single stderr line, "PROGRAM: error: ...", containing every
    fragment (a string, or a compiled pattern it must match)."""
    assert result.returncode == code, output(result)
    assert result.stderr.startswith(f"{program}: error: "), result.stderr
    assert result.stderr.count("\n") == 1, f"not one line:\n{result.stderr}"
    assert result.stderr.endswith("\n")
    for fragment in fragments:
        if isinstance(fragment, re.Pattern):
            assert fragment.search(result.stderr), result.stderr
        else:
            assert fragment in result.stderr


def assert_usage_error(result, program, *fragments):
    """Exit 2 with the usage on stderr, nothing on stdout, naming every fragment."""
    assert result.returncode == 2, output(result)
    assert f"usage: {program}" in result.stderr
    assert result.stdout == ""
    for fragment in fragments:
        assert fragment in result.stderr


def assert_complete_csvs(out, names):
    """Every CSV file NAMES in folder OUT ends with a newline, has the header's
    column count on every row and reads back under its schema, every joint or
    link in every frame; returns file name -> its sorted frame numbers."""
    frames = {}
    for name in names:
        path = os.path.join(out, name)
        text = read_text(path)
        assert text.endswith("\n"), f"{name} ends in a partial line"
        lines = text.splitlines()
        columns = lines[0].count(",")
        for number, line in enumerate(lines[1:], start=2):
            assert line.count(",") == columns, f"{name}: line {number}: {line!r}"
        schema = csv_files.SCHEMAS[name]
        table = (csv_files.read_stats(path) if schema is csv_files.STATS
                 else csv_files.read_csv(path, schema))
        if schema.key is not None:
            csv_files.per_key_rows(table)  # every joint or link in every frame
        frames[name] = sorted(set(table.frames.tolist()))
    return frames


def evaluate_means(evaluate_py, out, truth, *options, timeout=TIMEOUT_S):
    """Runs evaluate.py on tracker output OUT against sequence TRUTH with OPTIONS
    (limits); returns (the finished process, joint -> mean error in mm read from
    its --csv table, empty when it wrote none)."""
    table = os.path.join(out, "errors.csv")
    result = run(sys.executable, evaluate_py, out, "--truth", truth, "--csv", table, *options,
                 timeout=timeout)
    means = {}
    if os.path.exists(table):
        for line in read_text(table).splitlines()[1:]:
            cells = line.split(",")
            means[cells[0]] = float(cells[2])
    return result, means


@contextlib.contextmanager
def case(*names, **values):
    """Names the case of a table-driven test in its failure, as unittest's subTest
    did: with case("no output"): ... (the first failing case ends the test)."""
    try:
        yield
    except AssertionError as error:
        label = ", ".join([*map(str, names), *(f"{k}={v}" for k, v in values.items())])
        error.args = (f"[case {label}] {error}",)
        raise


def replace_once(text, pattern, replacement):
    """TEXT with the one match of regex PATTERN replaced; fails loudly when the
    data files changed so that the alteration no longer applies."""
    new_text, count = re.subn(pattern, replacement, text, flags=re.MULTILINE)
    if count != 1:
        raise AssertionError(f"pattern {pattern!r} matched {count} times, expected once")
    return new_text


def read_text(path):
    with open(path, encoding="utf-8") as stream:
        return stream.read()


def write_text(path, text):
    """Writes TEXT to PATH (its folders made); returns PATH."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write(text)
    return path
