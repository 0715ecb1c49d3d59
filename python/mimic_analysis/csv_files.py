"""The CSV files mimic writes, defined once for Python: the contract README.md
states under "Files" ("Sequence folder": the ground truth) and "mimic-track"
(the output folder's table).

Every file is a header row, then one row per frame (and per joint or link).
The readers check the header against the schema and every value, so an
analysis never runs silently on a shifted column, a NaN or a shuffled file.
Errors are CsvError, whose message is one line naming the file, the line and
the column.

python/mimic_csv.py runs main() to validate files: mimic_csv.py ground_truth/*.csv
"""

import argparse
import csv
import math
import os
import sys
from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np


class CsvError(ValueError):
    """A malformed CSV file. str(error) is one line: FILE: [line N: ][column C: ]what."""


class Schema(NamedTuple):
    name: str  # the file's usual name: messages, and picking a schema by file name
    columns: Tuple[str, ...]  # required leading columns, in this order
    key: Optional[str]  # column naming what a row is about (joint, link); None: one row per frame
    text: Tuple[str, ...] = ()  # columns kept as strings besides frame and key
    extra: bool = False  # whether further (numeric) columns may follow the required ones
    unknown: Tuple[str, ...] = ()  # numeric columns where nan means "not known"

    def is_numeric(self, column: str) -> bool:
        return column != "frame" and column != self.key and column not in self.text


# The column lists come from data/csv_columns.txt, the one definition the C++
# writers are built from too: "FILE: REQUIRED | FURTHER". A file with further
# columns accepts extra ones (the contract lets more follow). In the source
# tree this package is python/mimic_analysis and the file data/csv_columns.txt;
# installed, the package is share/mimic/python/mimic_analysis and the data is
# share/mimic itself.
_PROJECT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
COLUMNS_FILE = next((path for path in (os.path.join(_PROJECT, "data", "csv_columns.txt"),
                                       os.path.join(_PROJECT, "csv_columns.txt"))
                     if os.path.isfile(path)),
                    os.path.join(_PROJECT, "data", "csv_columns.txt"))


def read_columns_file(path: str = COLUMNS_FILE) -> Dict[str, Tuple[Tuple[str, ...], Tuple[str, ...]]]:
    """FILE -> (required columns, further columns) as data/csv_columns.txt defines them."""
    defined = {}
    with open(path, encoding="utf-8") as stream:
        for line in stream:
            line = line.strip()
            if not line or line.startswith("#") or ":" not in line:
                continue
            name, columns = line.split(":", 1)
            required, _, further = columns.partition("|")
            split = lambda text: tuple(c.strip() for c in text.split(",") if c.strip())  # noqa: E731
            defined[name.strip()] = (split(required), split(further))
    return defined


_DEFINED = read_columns_file()


def _schema(name: str, key: Optional[str], text: Tuple[str, ...] = (),
            unknown: Tuple[str, ...] = ()) -> Schema:
    required, further = _DEFINED[name]
    return Schema(name, required, key=key, text=text, extra=bool(further), unknown=unknown)


# Positions in metres in the camera frame; more columns (image u,v in pixels,
# ...) may follow, as the contract allows. mimic-track adds each joint's
# uncertainty: the standard deviation of x, y, z (m) and of its image position
# along the 1-sigma ellipse's longer axis (px), nan where not known (sigma_px
# behind the camera); the ground truth has none.
SIGMA_COLUMNS = ("sigma_x", "sigma_y", "sigma_z")
SIGMA_PX_COLUMN = "sigma_px"
JOINTS = _schema("joints.csv", key="joint", unknown=SIGMA_COLUMNS + (SIGMA_PX_COLUMN,))
# cam_from_link: translation (m) and rotation vector (rad).
POSES = _schema("poses.csv", key="link")
# Each link's motion from frame k-1 to k (zero at frame 0): dT (m), dR (rad).
MOTION = _schema("motion.csv", key="link")
# The tracker's per-frame record: status (STATUSES) first, then any numeric
# columns it measures (ms, iterations, points, residual_rms, ...); `message`
# (why a frame was lost or skipped) is text. capture_time and latency_ms are
# nan where no capture time was known.
STATS = _schema("stats.csv", key=None, text=("status", "message"),
                unknown=("capture_time", "latency_ms"))
# ok: tracked; recovered: tracked again after a loss; partial: a child link
# rides on its parent; lost: the tracker reports having lost the target;
# skipped: deliberately not processed (so joints.csv may have no row for it).
STATUSES = ("ok", "recovered", "partial", "lost", "skipped")
# The poses to act on, as the tracker's TrackStatusIsGood says.
GOOD_STATUSES = ("ok", "recovered")
SCHEMAS = {s.name: s for s in (JOINTS, POSES, MOTION, STATS)}


class Table:
    """A validated CSV file, column-wise.

    frames: int array, one per row; keys: list of str, one per row (empty
    strings when the schema has no key); numeric: column -> float array;
    text: column -> list of str.
    """

    def __init__(self, path: str, schema: Schema, header: List[str]):
        self.path = path
        self.schema = schema
        self.header = header
        self.frames = np.zeros(0, dtype=np.int64)
        self.keys: List[str] = []
        self.numeric: Dict[str, np.ndarray] = {}
        self.text: Dict[str, List[str]] = {}

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, column: str):
        if column == "frame":
            return self.frames
        if column == self.schema.key:
            return self.keys
        if column in self.numeric:
            return self.numeric[column]
        return self.text[column]

    def key_names(self) -> List[str]:
        """Distinct keys in order of first appearance."""
        return list(dict.fromkeys(self.keys))


def _check_header(path: str, header: List[str], schema: Schema) -> None:
    for i, column in enumerate(schema.columns):
        if i >= len(header):
            raise CsvError(f"{path}: header: missing column '{column}' "
                           f"(expected {','.join(schema.columns)} first)")
        if header[i] != column:
            raise CsvError(f"{path}: header: column {i + 1} is '{header[i]}', expected '{column}' "
                           f"(expected {','.join(schema.columns)} first)")
    if len(header) > len(schema.columns) and not schema.extra:
        raise CsvError(f"{path}: header: unexpected column '{header[len(schema.columns)]}' "
                       f"(expected exactly {','.join(schema.columns)})")
    seen = set()
    for column in header:
        if not column:
            raise CsvError(f"{path}: header: empty column name")
        if column in seen:
            raise CsvError(f"{path}: header: column '{column}' appears twice")
        seen.add(column)


def read_csv(path: str, schema: Schema) -> Table:
    """Reads and validates one file against `schema`. Raises CsvError, or OSError
    when the file cannot be opened."""
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = None
        for row in reader:
            if any(field.strip() for field in row):
                header = [field.strip() for field in row]
                break
        if header is None:
            raise CsvError(f"{path}: empty file (no header row)")
        _check_header(path, header, schema)
        table = Table(path, schema, header)

        numeric_columns = [c for c in header if schema.is_numeric(c)]
        frames: List[int] = []
        numeric: Dict[str, List[float]] = {c: [] for c in numeric_columns}
        text: Dict[str, List[str]] = {c: [] for c in header if c in schema.text}
        keys_in_frame = set()
        for row in reader:
            line = reader.line_num
            if not any(field.strip() for field in row):
                continue  # a trailing blank line is not a row
            if len(row) != len(header):
                raise CsvError(f"{path}: line {line}: {len(row)} fields, "
                               f"the header has {len(header)}")
            fields = dict(zip(header, (field.strip() for field in row)))
            try:
                frame = int(fields["frame"])
            except ValueError:
                raise CsvError(f"{path}: line {line}: column 'frame': "
                               f"'{fields['frame']}' is not an integer") from None
            if frame < 0:
                raise CsvError(f"{path}: line {line}: column 'frame': {frame} is negative")
            # Files are written frame by frame; anything else is a broken writer.
            if frames and frame < frames[-1]:
                raise CsvError(f"{path}: line {line}: column 'frame': frames not increasing "
                               f"({frame} after {frames[-1]})")
            if not frames or frame != frames[-1]:
                keys_in_frame = set()
            elif schema.key is None:
                raise CsvError(f"{path}: line {line}: column 'frame': frame {frame} repeated")
            if schema.key is not None:
                key = fields[schema.key]
                if not key:
                    raise CsvError(f"{path}: line {line}: column '{schema.key}': empty")
                if key in keys_in_frame:
                    raise CsvError(f"{path}: line {line}: column '{schema.key}': "
                                   f"'{key}' twice in frame {frame}")
                keys_in_frame.add(key)
                table.keys.append(key)
            else:
                table.keys.append("")
            for column in numeric_columns:
                try:
                    value = float(fields[column])
                except ValueError:
                    raise CsvError(f"{path}: line {line}: column '{column}': "
                                   f"'{fields[column]}' is not a number") from None
                if not math.isfinite(value) and not (math.isnan(value) and column in schema.unknown):
                    raise CsvError(f"{path}: line {line}: column '{column}': "
                                   f"'{fields[column]}' is not finite")
                numeric[column].append(value)
            for column in text:
                text[column].append(fields[column])
            frames.append(frame)

    table.frames = np.array(frames, dtype=np.int64)
    table.numeric = {c: np.array(v, dtype=np.float64) for c, v in numeric.items()}
    table.text = text
    return table


class JointTrack(NamedTuple):
    """joints.csv as tracks: frames (F,) ints; positions: joint -> (F, 3) metres;
    columns: joint -> {extra column -> (F,)} (e.g. u, v in pixels; the
    tracker's sigma_x, sigma_y, sigma_z, sigma_px: see sigma())."""
    frames: np.ndarray
    positions: Dict[str, np.ndarray]
    columns: Dict[str, Dict[str, np.ndarray]]

    def has_sigma(self) -> bool:
        """Whether the file has the uncertainty columns (the tracker's do, the
        ground truth's and older files do not)."""
        first = next(iter(self.columns.values()), {})
        return all(c in first for c in SIGMA_COLUMNS)

    def sigma(self, joint: str) -> Optional[np.ndarray]:
        """The joint's standard deviation along x, y, z, (F, 3) metres (nan where
        not known); None when the file has no uncertainty columns."""
        if not self.has_sigma():
            return None
        return np.column_stack([self.columns[joint][c] for c in SIGMA_COLUMNS])

    def sigma_px(self, joint: str) -> Optional[np.ndarray]:
        """The joint's image standard deviation, (F,) pixels, along the longer
        axis of its 1-sigma ellipse (nan where not known); None without the column."""
        return self.columns[joint].get(SIGMA_PX_COLUMN)


def per_key_rows(table: Table) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """Distinct frames, and for each key the row indices of its frames in order.
    Raises CsvError unless every key has a row in every frame."""
    frames = np.unique(table.frames)
    keys = np.array(table.keys, dtype=object)
    rows: Dict[str, np.ndarray] = {}
    for key in table.key_names():
        index = np.flatnonzero(keys == key)
        if len(index) != len(frames):
            missing = np.setdiff1d(frames, table.frames[index])
            raise CsvError(f"{table.path}: column '{table.schema.key}': '{key}' has no row "
                           f"in frame {int(missing[0])} ({len(missing)} frames without it)")
        rows[key] = index  # rows are in frame order, checked by read_csv
    return frames, rows


def read_joints(path: str) -> JointTrack:
    """Reads joints.csv into one track per joint (see JointTrack)."""
    table = read_csv(path, JOINTS)
    if len(table) == 0:
        raise CsvError(f"{path}: no rows after the header")
    for column in SIGMA_COLUMNS + (SIGMA_PX_COLUMN,):
        values = table.numeric.get(column)
        negative = [] if values is None else np.flatnonzero(np.nan_to_num(values, nan=0.0) < 0)
        if len(negative):
            i = int(negative[0])
            raise CsvError(f"{path}: frame {int(table.frames[i])}: joint '{table.keys[i]}': "
                           f"column '{column}': {table.numeric[column][i]:g} is negative "
                           f"(a standard deviation)")
    frames, rows = per_key_rows(table)
    xyz = np.column_stack([table.numeric[c] for c in ("x", "y", "z")])
    extra = [c for c in table.header[len(JOINTS.columns):]]
    positions = {joint: xyz[index] for joint, index in rows.items()}
    columns = {joint: {c: table.numeric[c][index] for c in extra} for joint, index in rows.items()}
    return JointTrack(frames, positions, columns)


def read_stats(path: str) -> Table:
    """Reads stats.csv (STATS) and checks that every status is one of STATUSES."""
    table = read_csv(path, STATS)
    for frame, status in zip(table.frames, table["status"]):
        if status not in STATUSES:
            raise CsvError(f"{path}: frame {int(frame)}: column 'status': '{status}' is not "
                           f"one of {', '.join(STATUSES)}")
    return table


# The robot's joint angles the tracker retargets the arm onto: one row per
# frame and robot joint, angle in radians.
ROBOT_JOINTS = _schema("robot_joints.csv", key="joint")
SCHEMAS[ROBOT_JOINTS.name] = ROBOT_JOINTS


class RobotJointTrack(NamedTuple):
    """robot_joints.csv as tracks: frames (F,) ints; angles: joint -> (F,) radians,
    joints in order of first appearance."""
    frames: np.ndarray
    angles: Dict[str, np.ndarray]


def read_robot_joints(path: str) -> RobotJointTrack:
    """Reads robot_joints.csv (ROBOT_JOINTS) into one track per robot joint; every
    joint needs a row in every frame. Raises CsvError, or OSError."""
    table = read_csv(path, ROBOT_JOINTS)
    if len(table) == 0:
        raise CsvError(f"{path}: no rows after the header")
    frames, rows = per_key_rows(table)
    angle = table.numeric["angle"]
    return RobotJointTrack(frames, {joint: angle[index] for joint, index in rows.items()})


def schema_for(path: str) -> Schema:
    """The schema of a file by its name (joints.csv, poses.csv, motion.csv, stats.csv)."""
    name = os.path.basename(path)
    if name not in SCHEMAS:
        raise CsvError(f"{path}: unknown CSV file name (known: {', '.join(SCHEMAS)})")
    return SCHEMAS[name]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Validate mimic CSV files (joints.csv, poses.csv, motion.csv, stats.csv) "
                    "against their schemas: header, finite numbers, frames in order, one row "
                    "per frame and key.")
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument("--schema", choices=sorted(SCHEMAS),
                        help="schema to use (default: from each file's name)")
    args = parser.parse_args(argv)
    failed = False
    for path in args.files:
        try:
            schema = SCHEMAS[args.schema] if args.schema else schema_for(path)
            table = read_stats(path) if schema is STATS else read_csv(path, schema)
            if schema.key is not None and len(table):
                frames, rows = per_key_rows(table)
                print(f"{path}: ok, {len(frames)} frames x {len(rows)} {schema.key}s")
            else:
                print(f"{path}: ok, {len(table)} rows")
        except (CsvError, OSError) as error:
            print(f"mimic_csv: error: {error}", file=sys.stderr)
            failed = True
    return 1 if failed else 0
