"""The robustness benchmark: generate, track and score every real-motion
scenario (motion capture played by mimic-synth), two tables.

Per scenario: frames; the wrist's 95th-percentile and largest motion per
frame in the image (pixels, from the ground truth); each joint's mean and
largest 3-D error (mm); the frames where every joint is within 20 mm; the
first frame past 20 mm; frames the tracker reported lost; frames it reported
ok while more than 50 mm off (missed losses); and the tracker's frames per
second (tracked frames over the sum of stats.csv's per-frame milliseconds,
the initialisation of frame 0 left out).

A second table checks the tracker's own uncertainty (joints.csv's sigma_x,
sigma_y, sigma_z) against its errors: over the frames reported ok after frame
0, every joint, the fraction of per-axis errors within one sigma, x, y, z and
all three together (68 % for Gaussian errors and a right sigma), and the
median sigma and median absolute per-axis error.

    /usr/bin/python3 python/robustness.py --bin build/bin --work out/robustness \\
        --markdown out/robustness/table.md [SCENARIO ...]

Without SCENARIO, every data/scenarios/real_*.yaml. --frames N caps each
scenario's length (the quick subset ctest runs).
"""

import argparse
import glob
import os
import subprocess
import sys
from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from mimic_analysis import csv_files

GOOD_MM = 20.0  # a joint within this is on track
MISSED_MM = 50.0  # reported ok while a joint is this far off: a missed loss
CALM_PX = 10.0  # the wrist moving less than this per frame: a track should come back
RECOVERY_FRAMES = 15  # ... within this many frames of the motion calming down
GOOD_STATUSES = csv_files.GOOD_STATUSES
SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Score(NamedTuple):
    scenario: str
    frames: int
    wrist_p95_px: float
    wrist_max_px: float
    joints: List[str]
    mean_mm: Dict[str, float]
    max_mm: Dict[str, float]
    good_frames: int  # every joint within GOOD_MM
    first_bad: Optional[int]  # the first frame with a joint past GOOD_MM; None: never
    lost: int
    missed: int  # reported ok while a joint is past MISSED_MM
    fps: float
    # The tracker's uncertainty against its errors (frames reported ok after
    # frame 0, every joint): how many per-axis errors were compared, the
    # fraction within one sigma per axis (x, y, z) and over all three, the
    # median sigma and median |error| over all axes (mm). Empty or nan when
    # the track has no sigma columns or no such frame.
    sigma_samples: int = 0
    within_sigma: Tuple[float, float, float] = (np.nan, np.nan, np.nan)
    within_sigma_all: float = np.nan
    median_sigma_mm: float = np.nan
    median_error_mm: float = np.nan
    # Frames the tracker reported partial (a link carried) and recovered.
    partial: int = 0
    recovered: int = 0
    # Off track: maximal runs of frames with a joint past GOOD_MM. Recovery:
    # frames from the first calm frame of a run (the wrist moving less than
    # CALM_PX) to the first frame back on track; the worst over the runs
    # that ended; inf when a run stayed off for more than RECOVERY_FRAMES
    # calm frames to the end of the clip, nan when there is nothing to tell.
    off_track_runs: int = 0
    worst_recovery: float = np.nan


def _wrist(joints: List[str]) -> str:
    """The joint the table follows: the wrist, else the chain's last joint."""
    return "wrist" if "wrist" in joints else joints[-1]


def _sigma_coverage(truth: csv_files.JointTrack, track: csv_files.JointTrack,
                    ok_frames: set) -> dict:
    """Score's sigma fields: each joint's per-axis error against its sigma over
    the frames reported ok, frame 0 (the initialisation: no estimate, zero
    covariance) left out; a non-finite error or sigma is not compared."""
    if not track.has_sigma():
        return {}
    row_of = {int(f): i for i, f in enumerate(truth.frames)}
    rows = [(k, row_of[int(f)]) for k, f in enumerate(track.frames)
            if int(f) in ok_frames and int(f) > 0 and int(f) in row_of]
    if not rows:
        return {}
    ks, ts = (np.array(index, dtype=int) for index in zip(*rows))
    errors, sigmas = [], []
    for joint in truth.positions:
        if joint not in track.positions:
            continue
        errors.append(np.abs(track.positions[joint][ks] - truth.positions[joint][ts]))
        sigmas.append(track.sigma(joint)[ks])
    if not errors:
        return {}
    error, sigma = np.concatenate(errors), np.concatenate(sigmas)  # (N, 3), metres
    usable = np.isfinite(error) & np.isfinite(sigma)
    within = (error <= sigma) & usable
    count = usable.sum(axis=0)
    fraction = lambda hits, n: float(hits / n) if n else np.nan  # noqa: E731
    return dict(
        sigma_samples=int(usable.sum()),
        within_sigma=tuple(fraction(within[:, a].sum(), count[a]) for a in range(3)),
        within_sigma_all=fraction(within.sum(), usable.sum()),
        median_sigma_mm=float(np.median(sigma[usable]) * 1000) if usable.any() else np.nan,
        median_error_mm=float(np.median(error[usable]) * 1000) if usable.any() else np.nan)


def _recovery(on_track: np.ndarray, step: np.ndarray) -> Tuple[int, float]:
    """(off-track runs, worst recovery in frames) as Score documents them;
    step[i] is the wrist's motion into frame i + 1."""
    calm = np.concatenate([[True], step < CALM_PX])  # into frame i
    runs, worst, i, n = 0, np.nan, 0, len(on_track)
    while i < n:
        if on_track[i]:
            i += 1
            continue
        start = i
        while i < n and not on_track[i]:
            i += 1
        runs += 1
        calm_frames = np.flatnonzero(calm[start:i + 1 if i < n else n])
        first_calm = start + int(calm_frames[0]) if calm_frames.size else None
        if i < n:  # back on track at frame i
            delay = 0.0 if first_calm is None else float(max(0, i - first_calm))
            worst = delay if np.isnan(worst) else max(worst, delay)
        elif first_calm is not None and n - first_calm > RECOVERY_FRAMES:
            worst = np.inf
    return runs, worst


def score(name: str, track_dir: str, truth_dir: str) -> Score:
    """Scores one tracker run against its sequence's ground truth."""
    truth = csv_files.read_joints(os.path.join(truth_dir, "ground_truth", "joints.csv"))
    track = csv_files.read_joints(os.path.join(track_dir, "joints.csv"))
    stats = csv_files.read_stats(os.path.join(track_dir, "stats.csv"))
    joints = list(truth.positions)
    frames = len(truth.frames)
    # Every frame of the truth: a frame the tracker never wrote counts as off.
    errors = np.full((frames, len(joints)), np.inf)
    row_of = {int(f): i for i, f in enumerate(truth.frames)}
    for j, joint in enumerate(joints):
        for k, frame in enumerate(track.frames):
            i = row_of.get(int(frame))
            if i is not None:
                d = track.positions[joint][k] - truth.positions[joint][i]
                errors[i, j] = np.linalg.norm(d) * 1000 if np.all(np.isfinite(d)) else np.inf
    worst = errors.max(axis=1)
    status = {int(f): s for f, s in zip(stats.frames, stats["status"])}
    ok = np.array([status.get(int(f)) in GOOD_STATUSES for f in truth.frames])
    bad = np.flatnonzero(worst > GOOD_MM)

    wrist = _wrist(joints)
    u, v = truth.columns[wrist]["u"], truth.columns[wrist]["v"]
    step = np.hypot(np.diff(u), np.diff(v)) if frames > 1 else np.zeros(1)
    # Tracking frames only: frame 0 is the initialisation.
    ms = np.nan_to_num(np.asarray(stats.numeric["ms"], dtype=float)[stats.frames > 0])
    finite = lambda values: values[np.isfinite(values)]  # noqa: E731
    runs, worst_recovery = _recovery(worst <= GOOD_MM, step if frames > 1 else np.zeros(0))
    return Score(
        scenario=name, frames=frames,
        wrist_p95_px=float(np.percentile(step, 95)), wrist_max_px=float(step.max()),
        joints=joints,
        mean_mm={j: float(np.mean(finite(errors[:, i]))) if finite(errors[:, i]).size else np.inf
                 for i, j in enumerate(joints)},
        max_mm={j: float(errors[:, i].max()) for i, j in enumerate(joints)},
        good_frames=int(np.count_nonzero(worst <= GOOD_MM)),
        first_bad=int(truth.frames[bad[0]]) if bad.size else None,
        lost=sum(1 for s in status.values() if s == "lost"),
        missed=int(np.count_nonzero(ok & (worst > MISSED_MM))),
        fps=float(len(ms) / (ms.sum() / 1000)) if ms.sum() > 0 else 0.0,
        partial=sum(1 for s in status.values() if s == "partial"),
        recovered=sum(1 for s in status.values() if s == "recovered"),
        off_track_runs=runs, worst_recovery=worst_recovery,
        **_sigma_coverage(truth, track, {f for f, s in status.items() if s in GOOD_STATUSES}))


def _mm(value: float, decimals: int = 1) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{decimals}f}"


def markdown(scores: List[Score]) -> str:
    """The table, one row per scenario."""
    joints = scores[0].joints if scores else []
    head = (["scenario", "frames", "wrist px/frame p95", "max"] +
            [f"{j} mean / max mm" for j in joints] +
            [f"frames within {GOOD_MM:.0f} mm", f"first past {GOOD_MM:.0f} mm", "lost",
             "partial", "recovered", f"ok but > {MISSED_MM:.0f} mm", "off-track runs",
             "worst recovery, frames", "fps"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in scores:
        cells = [s.scenario, str(s.frames), f"{s.wrist_p95_px:.1f}", f"{s.wrist_max_px:.1f}"]
        cells += [f"{_mm(s.mean_mm.get(j, np.inf))} / {_mm(s.max_mm.get(j, np.inf))}"
                  for j in joints]
        cells += [f"{s.good_frames} of {s.frames}",
                  "never" if s.first_bad is None else str(s.first_bad), str(s.lost),
                  str(s.partial), str(s.recovered), str(s.missed), str(s.off_track_runs),
                  _frames(s.worst_recovery), f"{s.fps:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _frames(value: float) -> str:
    return "-" if np.isnan(value) else "never" if np.isinf(value) else f"{value:.0f}"


def _percent(fraction: float) -> str:
    return "-" if not np.isfinite(fraction) else f"{100 * fraction:.0f} %"


def uncertainty_markdown(scores: List[Score]) -> str:
    """The uncertainty table, one row per scenario: the fraction of per-axis
    errors within the tracker's one sigma over the frames it reported ok (after
    frame 0), per axis and overall, and the median sigma and |error|. For
    Gaussian errors and a right sigma, 68 % are within one sigma; less means
    the tracker is overconfident, more that it is too cautious."""
    head = ["scenario", "axis errors compared", "within 1 sigma: x", "y", "z", "all",
            "median sigma mm", "median abs error mm"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in scores:
        cells = [s.scenario, str(s.sigma_samples)]
        cells += [_percent(f) for f in s.within_sigma] + [_percent(s.within_sigma_all)]
        cells += [_mm(s.median_sigma_mm, 2), _mm(s.median_error_mm, 2)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _run(command: List[str]) -> None:
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)}: exit {result.returncode}\n{result.stderr}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                        help="scenario files (default: data/scenarios/real_*.yaml)")
    parser.add_argument("--bin", default=os.path.join(SOURCE_DIR, "build", "bin"),
                        help="the folder of mimic-synth and mimic-track (default: build/bin)")
    parser.add_argument("--work", default=os.path.join(SOURCE_DIR, "out", "robustness"),
                        help="where the sequences and tracks go (default: out/robustness)")
    parser.add_argument("--frames", type=int, help="at most N frames of each scenario")
    parser.add_argument("--markdown", help="also write the table to this file")
    parser.add_argument("--keep", action="store_true",
                        help="keep existing sequences of the same name (skip generating)")
    parser.add_argument("--track-arg", action="append", default=[], metavar="ARG",
                        help="pass ARG to every mimic-track run, repeatable: e.g. "
                             "--track-arg=--solve --track-arg=decomposed")
    args = parser.parse_args(argv)
    scenarios = args.scenarios or sorted(
        glob.glob(os.path.join(SOURCE_DIR, "data", "scenarios", "real_*.yaml")))
    if not scenarios:
        print("robustness.py: no scenarios", file=sys.stderr)
        return 2
    synth, track = (os.path.join(args.bin, name) for name in ("mimic-synth", "mimic-track"))
    for program in (synth, track):
        if not os.access(program, os.X_OK):
            print(f"robustness.py: {program}: not found (build first, or give --bin)",
                  file=sys.stderr)
            return 2
    scores = []
    try:
        for path in scenarios:
            name = os.path.splitext(os.path.basename(path))[0]
            sequence = os.path.join(args.work, name)
            tracked = os.path.join(args.work, name + "_track")
            frames = ["--frames", str(args.frames)] if args.frames else []
            if not (args.keep and os.path.isdir(sequence)):
                _run([synth, path, "-o", sequence, "--quiet", *frames])
            _run([track, sequence, "-o", tracked, "--quiet", *args.track_arg])
            scores.append(score(name, tracked, sequence))
            print(f"robustness.py: {name}: {scores[-1].good_frames} of {scores[-1].frames} "
                  f"frames within {GOOD_MM:.0f} mm", file=sys.stderr)
    except (RuntimeError, OSError, csv_files.CsvError) as e:
        print(f"robustness.py: error: {e}", file=sys.stderr)
        return 1
    table = markdown(scores) + "\n" + uncertainty_markdown(scores)
    print(table, end="")
    if args.markdown:
        os.makedirs(os.path.dirname(os.path.abspath(args.markdown)), exist_ok=True)
        with open(args.markdown, "w", encoding="utf-8") as stream:
            stream.write(table)
    return 0
