"""Compares a tracker's joint estimates with a sequence's ground truth.

Prints, per joint, the seed paper's accuracy figures (the table of README.md
"Accuracy on the synthetic benchmarks") over the frames the tracker wrote:
the mean of the 3-D error magnitude |p_est - p_true| (mm), its variance
(cm^2, as the seed reports it), its maximum (mm) and its RMS (mm), next to
the seed's own mean and variance for the joints it names (shoulder, elbow,
wrist); then that error split along the camera's optical axis and across it,
the mean of |dz| (depth, mm) and of sqrt(dx^2 + dy^2) (across, mm), which
shows whether it lies along the line of sight or in the image. Also how many
frames were evaluated, missing, skipped or dropped, and, when
TRACK_DIR/stats.csv exists, lost. A live run (a camera) drops the frames that
arrived while the tracker was busy; stats.csv's `dropped` column counts them
before each frame, so they are reported as dropped, not missing
(--max-dropped limits them).

  evaluate.py out/track --truth build/sequences/seed_arm \\
      --max-mean all=0.6 --max-var wrist=0.01 --max-lost 0 --markdown out/track/table.md

Inputs: TRACK_DIR/joints.csv and SEQUENCE_DIR/ground_truth/joints.csv
(frame,joint,x,y,z,... in metres, in camera coordinates: z along the optical
axis), optionally TRACK_DIR/stats.csv (frame,status,...; see csv_files.STATS).

Exit status: 0 when every check holds; 1 when a --max-* limit is exceeded
or a ground-truth frame has no tracker row and stats.csv does not say it was
skipped or dropped (one "FAIL ..." line each on stdout, after the table); 2 on bad input
(missing or malformed file, joints that differ between the files, ...: one
line on stderr naming the file) or a bad command line.
"""

import argparse
import math
import os
import sys
from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from . import csv_files

# The seed's results on its benchmark (README.md "Accuracy on the synthetic
# benchmarks", the seed's columns): mean error (mm), variance (cm^2).
SEED = {"shoulder": (0.567, 0.003976), "elbow": (0.496, 0.002582), "wrist": (0.552, 0.009226)}

# What each --max-* option limits: the JointError field and its unit.
LIMITS = {"mean": ("mean_mm", "mm"), "variance": ("variance_cm2", "cm^2"), "max": ("max_mm", "mm")}

# New columns go at the end: readers (tests/harness.py) index the older ones.
CSV_HEADER = ("joint", "frames", "mean_mm", "variance_cm2", "max_mm", "rms_mm",
              "depth_mm", "across_mm")
TABLE_HEADER = ("joint", "mean (mm)", "variance (cm^2)", "max (mm)", "RMS (mm)",
                "seed mean (mm)", "seed variance (cm^2)", "depth (mm)", "across (mm)")
MAX_FRAMES_LISTED = 5


class InputError(ValueError):
    """Bad input that is not a CSV syntax error. str(error) is one line: FILE: what."""


class JointError(NamedTuple):
    joint: str
    frames: int
    mean_mm: float
    variance_cm2: float  # population variance (divides by frames) of the error in cm
    max_mm: float
    rms_mm: float
    depth_mm: float  # mean |dz|: along the optical axis (joints.csv is in camera coordinates)
    across_mm: float  # mean sqrt(dx^2 + dy^2): in the image plane's directions


class Evaluation(NamedTuple):
    track_path: str
    truth_path: str
    joints: List[JointError]  # in the ground truth's order
    truth_frames: int
    evaluated: int
    missing: List[int]  # ground-truth frames without tracker rows, not marked skipped
    skipped: List[int]  # ground-truth frames without tracker rows that stats.csv marks skipped
    lost: Optional[int]  # frames stats.csv marks lost; None without stats.csv
    dropped: List[int] = []  # ground-truth frames a live source dropped (stats.csv's `dropped`)


class Threshold(NamedTuple):
    kind: str  # key of LIMITS
    joint: str  # a joint name or "all"
    limit: float
    option: str  # as given on the command line, for messages


def joint_error(joint: str, estimate: np.ndarray, truth: np.ndarray) -> JointError:
    """Statistics of |estimate - truth| over rows of (F, 3) positions in metres."""
    offset = estimate - truth
    error = np.linalg.norm(offset, axis=1)
    # ddof=0: the seed does not say which, and this one makes RMS^2 = mean^2 +
    # variance exactly and stays defined for a single frame.
    return JointError(joint, len(error), float(np.mean(error)) * 1e3,
                      float(np.var(error * 1e2)), float(np.max(error)) * 1e3,
                      math.sqrt(float(np.mean(error * error))) * 1e3,
                      float(np.mean(np.abs(offset[:, 2]))) * 1e3,
                      float(np.mean(np.linalg.norm(offset[:, :2], axis=1))) * 1e3)


def _frame_list(frames) -> str:
    shown = ", ".join(str(int(f)) for f in frames[:MAX_FRAMES_LISTED])
    return shown + (", ..." if len(frames) > MAX_FRAMES_LISTED else "")


def match_truth(track: csv_files.JointTrack, truth: csv_files.JointTrack,
                track_path: str, truth_path: str) -> np.ndarray:
    """The ground truth's row of each of the tracker's frames (an index into
    truth.frames, one per track.frames). Raises InputError unless both name the
    same joints and every tracker frame is in the truth."""
    if set(track.positions) != set(truth.positions):
        absent = [j for j in truth.positions if j not in track.positions]
        extra = [j for j in track.positions if j not in truth.positions]
        what = "; ".join(part for part in (
            "no " + ", ".join(absent) if absent else "",
            "unknown " + ", ".join(extra) if extra else "") if part)
        raise InputError(f"{track_path}: joints differ from {truth_path}: {what}")
    # A frame the truth lacks means the wrong sequence, not a tracking error.
    unknown = np.setdiff1d(track.frames, truth.frames)
    if unknown.size:
        raise InputError(f"{track_path}: frame {int(unknown[0])} is not in {truth_path} "
                         f"({unknown.size} such frames)")
    return np.searchsorted(truth.frames, track.frames)  # both sorted, track's a subset


def _first_frames(track: csv_files.JointTrack, count: int) -> csv_files.JointTrack:
    kept = track.frames < count
    return csv_files.JointTrack(
        track.frames[kept], {j: p[kept] for j, p in track.positions.items()},
        {j: {c: v[kept] for c, v in cols.items()} for j, cols in track.columns.items()})


def evaluate(track_dir: str, truth_dir: str, first: Optional[int] = None) -> Evaluation:
    """Reads and compares the files, over the truth's first `first` frames when
    given. Raises csv_files.CsvError, InputError or OSError."""
    truth_path = os.path.join(truth_dir, "ground_truth", "joints.csv")
    track_path = os.path.join(track_dir, "joints.csv")
    stats_path = os.path.join(track_dir, "stats.csv")
    truth = csv_files.read_joints(truth_path)
    track = csv_files.read_joints(track_path)
    if first is not None:
        truth, track = _first_frames(truth, first), _first_frames(track, first)
    rows = match_truth(track, truth, track_path, truth_path)

    lost = None
    skipped_by_tracker = np.zeros(0, dtype=np.int64)
    dropped_by_source = np.zeros(0, dtype=np.int64)
    # lexists: a dangling link is a broken output folder, not an absent file.
    if os.path.lexists(stats_path):
        stats = csv_files.read_stats(stats_path)
        in_range = stats.frames < first if first is not None else np.ones(len(stats), bool)
        unknown = np.setdiff1d(stats.frames[in_range], truth.frames)
        if unknown.size:
            raise InputError(f"{stats_path}: frame {int(unknown[0])} is not in {truth_path} "
                             f"({unknown.size} such frames)")
        status = np.array(stats["status"], dtype=object)
        lost = int(np.count_nonzero((status == "lost") & in_range))
        skipped_by_tracker = stats.frames[status == "skipped"]
        if "dropped" in stats.numeric:
            # Frame k with `dropped` d: frames k-d .. k-1 never reached the tracker.
            counts = np.nan_to_num(stats.numeric["dropped"]).astype(np.int64)
            dropped_by_source = np.array(
                [f for k, d in zip(stats.frames, counts) for f in range(k - d, k)],
                dtype=np.int64)

    absent_frames = np.setdiff1d(truth.frames, track.frames)
    excused = np.isin(absent_frames, skipped_by_tracker)
    dropped = np.isin(absent_frames, dropped_by_source) & ~excused
    joints = [joint_error(joint, track.positions[joint], truth.positions[joint][rows])
              for joint in truth.positions]
    return Evaluation(track_path, truth_path, joints, len(truth.frames), len(track.frames),
                      [int(f) for f in absent_frames[~excused & ~dropped]],
                      [int(f) for f in absent_frames[excused]], lost,
                      [int(f) for f in absent_frames[dropped]])


def table_rows(evaluation: Evaluation) -> List[Tuple[str, ...]]:
    """The table's cells as text, header first; precision as the seed gives its figures."""
    rows = [TABLE_HEADER]
    for e in evaluation.joints:
        seed = SEED.get(e.joint)
        rows.append((e.joint, f"{e.mean_mm:.3f}", f"{e.variance_cm2:.6f}", f"{e.max_mm:.3f}",
                     f"{e.rms_mm:.3f}", f"{seed[0]:.3f}" if seed else "-",
                     f"{seed[1]:.6f}" if seed else "-", f"{e.depth_mm:.3f}",
                     f"{e.across_mm:.3f}"))
    return rows


def summary(evaluation: Evaluation) -> str:
    text = (f"frames: {evaluation.evaluated} evaluated of {evaluation.truth_frames} in the "
            f"ground truth, {len(evaluation.missing)} missing, "
            f"{len(evaluation.skipped)} skipped")
    if evaluation.dropped:
        text += f", {len(evaluation.dropped)} dropped by the live source"
    if evaluation.lost is not None:
        text += f"; {evaluation.lost} lost (stats.csv)"
    return text


def format_plain(evaluation: Evaluation) -> str:
    rows = table_rows(evaluation)
    widths = [max(len(row[i]) for row in rows) for i in range(len(TABLE_HEADER))]

    def line(cells):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    lines = [line(rows[0]), "  ".join("-" * w for w in widths)]
    lines += [line(row) for row in rows[1:]]
    lines.append(summary(evaluation))
    return "\n".join(lines) + "\n"


def format_markdown(evaluation: Evaluation) -> str:
    rows = table_rows(evaluation)
    lines = ["| " + " | ".join(rows[0]) + " |",
             "|---|" + "---:|" * (len(TABLE_HEADER) - 1)]
    lines += ["| " + " | ".join(row) + " |" for row in rows[1:]]
    lines += ["", summary(evaluation)]
    return "\n".join(lines) + "\n"


def format_csv(evaluation: Evaluation) -> str:
    # repr: every digit, so that analyses of the file lose nothing to rounding.
    lines = [",".join(CSV_HEADER)]
    lines += [",".join([e.joint, str(e.frames)] + [repr(v) for v in e[2:]])
              for e in evaluation.joints]
    return "\n".join(lines) + "\n"


def _shown(value: float, limit: float) -> str:
    # Enough digits that a value just above its limit never prints as equal to it.
    for digits in range(6, 18):
        text = f"{value:.{digits}g}"
        if float(text) > limit:
            return text
    return repr(value)


def failures(evaluation: Evaluation, thresholds: List[Threshold],
             max_lost: Optional[int], max_dropped: Optional[int] = None) -> List[str]:
    """One "FAIL ..." line per violated check."""
    lines = []
    if evaluation.missing:
        count = len(evaluation.missing)
        lines.append(f"FAIL {count} frame{'s' if count != 1 else ''} of the ground truth "
                     f"without a row in {evaluation.track_path} "
                     f"(frame{'s' if count != 1 else ''} {_frame_list(evaluation.missing)})")
    for t in thresholds:
        field, unit = LIMITS[t.kind]
        for e in evaluation.joints:
            value = getattr(e, field)
            if t.joint in ("all", e.joint) and value > t.limit:
                lines.append(f"FAIL {e.joint} {t.kind} {_shown(value, t.limit)} {unit} > "
                             f"{t.limit:g} {unit}")
    if max_lost is not None and evaluation.lost is not None and evaluation.lost > max_lost:
        lines.append(f"FAIL lost {evaluation.lost} frames > {max_lost}")
    if max_dropped is not None and len(evaluation.dropped) > max_dropped:
        lines.append(f"FAIL dropped {len(evaluation.dropped)} frames > {max_dropped}")
    return lines


def _threshold(kind: str, option: str):
    def parse(text: str) -> Threshold:
        joint, sep, value = text.rpartition("=")
        try:
            limit = float(value)
        except ValueError:
            limit = math.nan
        if not sep or not joint or not math.isfinite(limit) or limit < 0:
            raise argparse.ArgumentTypeError(f"'{text}': expected JOINT=LIMIT (JOINT a joint "
                                             f"name or 'all', LIMIT a number >= 0)")
        return Threshold(kind, joint, limit, f"{option} {text}")
    return parse


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"'{text}': expected a whole number >= 0")
    return value


def _write(path: str, text: str) -> None:
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write(text)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Compare a tracker's joints.csv with a sequence's ground truth: per joint "
                    "the mean (mm), variance (cm^2), maximum (mm) and RMS (mm) of the 3-D "
                    "error, next to the seed paper's figures, and its mean along the optical "
                    "axis (depth, mm) and across it (mm). Exit 0 ok, 1 a check failed, "
                    "2 bad input.",
        epilog="JOINT is a joint name or 'all'; each option may be repeated.")
    parser.add_argument("track", metavar="TRACK_DIR",
                        help="tracker output: joints.csv, optionally stats.csv")
    parser.add_argument("--truth", metavar="SEQUENCE_DIR", required=True,
                        help="sequence folder with ground_truth/joints.csv")
    parser.add_argument("--max-mean", metavar="JOINT=MM", type=_threshold("mean", "--max-mean"),
                        action="append", default=[], help="fail when the mean error exceeds MM")
    parser.add_argument("--max-var", metavar="JOINT=CM2", type=_threshold("variance", "--max-var"),
                        action="append", default=[],
                        help="fail when the error's variance exceeds CM2 (cm^2)")
    parser.add_argument("--max-max", metavar="JOINT=MM", type=_threshold("max", "--max-max"),
                        action="append", default=[],
                        help="fail when the largest error exceeds MM")
    parser.add_argument("--max-lost", metavar="N", type=_count,
                        help="fail when stats.csv marks more than N frames lost "
                             "(stats.csv then required)")
    parser.add_argument("--first", metavar="N", type=_count,
                        help="evaluate the ground truth's first N frames only (a run that "
                             "was stopped early)")
    parser.add_argument("--max-dropped", metavar="N", type=_count,
                        help="fail when a live source dropped more than N of the ground "
                             "truth's frames (stats.csv's dropped column)")
    parser.add_argument("--csv", metavar="OUT.csv",
                        help="write joint,frames,mean_mm,variance_cm2,max_mm,rms_mm,depth_mm,"
                             "across_mm")
    parser.add_argument("--markdown", metavar="OUT.md", help="write the table as Markdown")
    args = parser.parse_args(argv)
    thresholds = args.max_mean + args.max_var + args.max_max

    try:
        evaluation = evaluate(args.track, args.truth, args.first)
        names = [e.joint for e in evaluation.joints]
        for t in thresholds:
            if t.joint != "all" and t.joint not in names:
                raise InputError(f"{evaluation.truth_path}: no joint '{t.joint}' (in "
                                 f"{t.option}; joints: {', '.join(names)})")
        if args.max_lost is not None and evaluation.lost is None:
            raise InputError(f"{os.path.join(args.track, 'stats.csv')}: no such file "
                             f"(--max-lost needs it)")
        # Written before the checks, so that a failing run still leaves its figures.
        for path, text in ((args.csv, format_csv), (args.markdown, format_markdown)):
            if path:
                try:
                    _write(path, text(evaluation))
                except OSError as error:
                    raise InputError(f"{path}: cannot write: {error.strerror}") from None
    except (csv_files.CsvError, InputError) as error:
        print(f"evaluate: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"evaluate: error: {error.filename}: {error.strerror}", file=sys.stderr)
        return 2

    sys.stdout.write(format_plain(evaluation))
    lines = failures(evaluation, thresholds, args.max_lost, args.max_dropped)
    for line in lines:
        print(line)
    return 1 if lines else 0

