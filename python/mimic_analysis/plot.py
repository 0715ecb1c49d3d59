"""Figures of a tracker run, as PNG files, with or without ground truth.

From TRACK_DIR (what mimic-track -o TRACK_DIR writes):

  errors.png        3-D position error of each joint over time (mm); only with --truth
  trajectories.png  x, y, z of each joint over time (m, camera frame), three stacked
                    axes: the estimate solid, the truth dashed (with --truth)
  timing.png        milliseconds per frame, split into the steps (pyramid, visibility
                    and projection, solve), and observation points per frame
  robot_joints.png  the robot's joint angles over time (degrees); only when
                    TRACK_DIR/robot_joints.csv exists

Frames stats.csv marks lost (red) or skipped (grey) are shaded in every plot
over time. Figure sizes are FIGURE_SIZES (inches) times --dpi, exactly.

  plot.py build/tracks/seed_arm --truth build/sequences/seed_arm
  plot.py out/track -o /tmp/plots --dpi 150

Inputs: TRACK_DIR/joints.csv (frame,joint,x,y,z,...) and TRACK_DIR/stats.csv
(frame,status,...), both required; TRACK_DIR/robot_joints.csv
(frame,joint,angle) if present; SEQUENCE_DIR/ground_truth/joints.csv with
--truth. OUT_DIR (default TRACK_DIR/plots) is created if needed. Prints the
path of each file written. Exit status 0, or 2 on bad input (one line on
stderr naming the file) or a bad command line.

As a module: load() reads and checks the inputs into TrackData, the draw_*
functions draw one figure into a matplotlib Figure or SubFigure, and
write_plots() saves every figure the data allows (report.py uses them).
"""

import argparse
import math
import os
import sys
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple

import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
import numpy as np  # noqa: E402

from . import csv_files, evaluate, timing  # noqa: E402

# Inches; pixels are these times the dpi.
FIGURE_SIZES = {
    "errors": (10.0, 5.0),
    "trajectories": (10.0, 8.0),
    "timing": (10.0, 6.5),
    "robot_joints": (10.0, 5.0),
}
DEFAULT_DPI = 100
LOST_COLOR = "tab:red"
SKIPPED_COLOR = "0.55"
STEP_LABELS = (("ms_pyramid", "pyramid"), ("ms_visibility", "visibility and projection"),
               ("ms_solve", "solve"))
STEP_COLORS = ("#9ecae1", "#fdae6b", "#74c476")
AXIS_LABELS = ("x (m, right)", "y (m, down)", "z (m, forward)")  # the camera frame's axes


class TrackData(NamedTuple):
    track_dir: str
    joints: csv_files.JointTrack  # TRACK_DIR/joints.csv
    stats: csv_files.Table  # TRACK_DIR/stats.csv
    robot: Optional[csv_files.RobotJointTrack]  # TRACK_DIR/robot_joints.csv, if present
    truth_dir: Optional[str]
    truth: Optional[csv_files.JointTrack]  # SEQUENCE_DIR/ground_truth/joints.csv
    truth_rows: Optional[np.ndarray]  # the truth's row of each of joints.frames


def load(track_dir: str, truth_dir: Optional[str] = None) -> TrackData:
    """Reads and checks the inputs. Raises csv_files.CsvError, evaluate.InputError
    or OSError, each naming the file."""
    joints_path = os.path.join(track_dir, "joints.csv")
    joints = csv_files.read_joints(joints_path)
    stats = csv_files.read_stats(os.path.join(track_dir, "stats.csv"))
    robot_path = os.path.join(track_dir, "robot_joints.csv")
    # lexists: a dangling link is a broken output folder, not an absent file.
    robot = csv_files.read_robot_joints(robot_path) if os.path.lexists(robot_path) else None
    truth = rows = None
    if truth_dir is not None:
        truth_path = os.path.join(truth_dir, "ground_truth", "joints.csv")
        truth = csv_files.read_joints(truth_path)
        rows = evaluate.match_truth(joints, truth, joints_path, truth_path)
    return TrackData(track_dir, joints, stats, robot, truth_dir, truth, rows)


def joint_colors(names: List[str]) -> Dict[str, str]:
    """One colour per joint, the same in every figure."""
    return {name: f"C{i % 10}" for i, name in enumerate(names)}


def figure_pixels(name: str, dpi: float) -> Tuple[int, int]:
    """(width, height) in pixels of the figure `name` saved at `dpi`, as Agg sizes it."""
    w, h = FIGURE_SIZES[name]
    return int(w * dpi), int(h * dpi)


def _gapped(frames: np.ndarray, values: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """frames, values with a NaN inserted wherever frames are missing, so that a
    line is not drawn across frames without a row."""
    frames = np.asarray(frames, dtype=float)
    values = np.asarray(values, dtype=float)
    gaps = np.flatnonzero(np.diff(frames) > 1) + 1
    if gaps.size == 0:
        return frames, values
    return np.insert(frames, gaps, np.nan), np.insert(values, gaps, np.nan)


def _runs(frames: np.ndarray) -> List[Tuple[int, int]]:
    """Consecutive runs [(first, last), ...] of sorted frame numbers."""
    runs: List[Tuple[int, int]] = []
    for f in frames:
        f = int(f)
        if runs and f == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], f)
        else:
            runs.append((f, f))
    return runs


def status_frames(stats: csv_files.Table, status: str) -> np.ndarray:
    return stats.frames[np.array(stats["status"], dtype=object) == status]


def mark_status(ax, stats: csv_files.Table) -> List:
    """Shades the frames stats.csv marks lost or skipped; legend handles for those present."""
    handles = []
    for status, color in (("lost", LOST_COLOR), ("skipped", SKIPPED_COLOR)):
        frames = status_frames(stats, status)
        for first, last in _runs(frames):
            ax.axvspan(first - 0.5, last + 0.5, color=color, alpha=0.18, lw=0, zorder=0)
        if frames.size:
            handles.append(Patch(color=color, alpha=0.3, label=f"{status} ({frames.size})"))
    return handles


def _frame_axis(ax, stats: csv_files.Table) -> None:
    if len(stats):
        ax.set_xlim(stats.frames.min() - 0.5, stats.frames.max() + 0.5)
    ax.grid(True, alpha=0.3)


def _title(data: TrackData) -> str:
    return os.path.basename(os.path.normpath(data.track_dir)) or data.track_dir


def errors_mm(data: TrackData) -> Dict[str, np.ndarray]:
    """Per joint, |estimate - truth| in mm at each of data.joints.frames."""
    return {joint: np.linalg.norm(p - data.truth.positions[joint][data.truth_rows], axis=1) * 1e3
            for joint, p in data.joints.positions.items()}


def draw_errors(fig, data: TrackData) -> None:
    """3-D position error over time per joint (needs data.truth)."""
    ax = fig.subplots()
    colors = joint_colors(list(data.joints.positions))
    frames = data.joints.frames
    for joint, error in errors_mm(data).items():
        x, y = _gapped(frames, error)
        ax.plot(x, y, color=colors[joint], lw=1.2,
                label=f"{joint} (mean {np.mean(error):.3f}, max {np.max(error):.3f} mm)")
    handles = ax.get_legend_handles_labels()[0] + mark_status(ax, data.stats)
    _frame_axis(ax, data.stats)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("frame")
    ax.set_ylabel("3-D position error (mm)")
    ax.set_title(f"{_title(data)}: 3-D joint position error |estimate - truth|")
    ax.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.85)


def draw_trajectories(fig, data: TrackData) -> None:
    """x, y, z over time per joint, three stacked axes; truth dashed when present."""
    axes = fig.subplots(3, 1, sharex=True)
    names = list(data.joints.positions)
    colors = joint_colors(names)
    for i, (ax, axis) in enumerate(zip(axes, AXIS_LABELS)):
        for joint in names:
            x, y = _gapped(data.joints.frames, data.joints.positions[joint][:, i])
            ax.plot(x, y, color=colors[joint], lw=1.3)
            if data.truth is not None:
                x, y = _gapped(data.truth.frames, data.truth.positions[joint][:, i])
                ax.plot(x, y, color=colors[joint], lw=1.1, ls=(0, (4, 3)), alpha=0.9)
        status = mark_status(ax, data.stats)
        _frame_axis(ax, data.stats)
        ax.set_ylabel(axis)
    axes[-1].set_xlabel("frame")
    handles = [Line2D([], [], color=colors[j], lw=2, label=j) for j in names]
    handles.append(Line2D([], [], color="k", lw=1.3, label="estimate"))
    if data.truth is not None:
        handles.append(Line2D([], [], color="k", lw=1.1, ls=(0, (4, 3)), label="truth"))
    handles += status
    axes[0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0),
                   fontsize="small", borderaxespad=0)
    what = " (solid: estimate, dashed: truth)" if data.truth is not None else ", estimated"
    fig.suptitle(f"{_title(data)}: joint positions in the camera frame{what}")


def draw_timing(fig, data: TrackData) -> None:
    """ms per frame split into steps, and observation points per frame, from stats.csv."""
    stats = data.stats
    ax_ms, ax_points = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    frames = stats.frames.astype(float)
    # A skipped frame was not tracked: its zeros are no measurement, left as gaps.
    skipped = np.array(stats["status"], dtype=object) == "skipped"

    def measured(column):
        return np.where(skipped, np.nan, stats[column])

    status_handles = mark_status(ax_ms, stats)
    mark_status(ax_points, stats)
    title = f"{_title(data)}: time per frame and observation points"
    if "ms" in stats.numeric:
        steps = [(c, label, color) for (c, label), color in zip(STEP_LABELS, STEP_COLORS)
                 if c in stats.numeric]
        if steps:
            ax_ms.stackplot(frames, *[measured(c) for c, _, _ in steps],
                            labels=[label for _, label, _ in steps],
                            colors=[color for _, _, color in steps], step=None, alpha=0.9)
        ax_ms.plot(frames, measured("ms"), color="k", lw=0.9, label="total")
        # Frame 0 (the initialisation) takes many times longer than the rest:
        # the scale follows the tracked frames and frame 0 is written in.
        later = (stats.frames > 0) & ~skipped
        if later.any():
            top = float(np.max(stats["ms"][later])) * 1.12
            first = stats.frames == 0
            if first.any() and float(stats["ms"][first][0]) > top:
                ax_ms.annotate(f"frame 0 (initialisation): {float(stats['ms'][first][0]):.1f} ms",
                               xy=(0, top), xytext=(6, -12), textcoords="offset points",
                               fontsize="small", va="top",
                               arrowprops=dict(arrowstyle="->", lw=0.8))
            if top > 0:
                ax_ms.set_ylim(0, top)
        try:
            medians, tracked = timing.run_medians(stats.path)
            ax_ms.axhline(medians["ms"], color="k", lw=0.8, ls=":",
                          label=f"median {medians['ms']:.2f} ms")
            title = (f"{_title(data)}: time per frame (median {medians['ms']:.2f} ms over "
                     f"{tracked} frames, frame 0 left out)")
        except (csv_files.CsvError, KeyError):
            pass
        handles = ax_ms.get_legend_handles_labels()[0] + status_handles
        ax_ms.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0),
                     fontsize="small", borderaxespad=0)
    else:
        ax_ms.text(0.5, 0.5, f"{stats.path}: no 'ms' column", ha="center", va="center",
                   transform=ax_ms.transAxes)
    ax_ms.set_ylabel("time (ms)")
    ax_ms.set_ylim(bottom=0)
    fig.suptitle(title)
    _frame_axis(ax_ms, stats)

    if "points" in stats.numeric:
        ax_points.plot(frames, measured("points"), color="C0", lw=1.2,
                       label="observation points")
        lost = np.array(stats["status"], dtype=object) == "lost"
        if lost.any():
            ax_points.plot(frames[lost], stats["points"][lost], ls="none", marker="x",
                           color=LOST_COLOR, ms=5, label="lost")
        ax_points.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize="small",
                         borderaxespad=0)
    else:
        ax_points.text(0.5, 0.5, f"{stats.path}: no 'points' column", ha="center",
                       va="center", transform=ax_points.transAxes)
    ax_points.set_ylabel("observation points")
    ax_points.set_xlabel("frame")
    _frame_axis(ax_points, stats)


def draw_robot_joints(fig, data: TrackData) -> None:
    """The robot's joint angles over time in degrees (needs data.robot)."""
    ax = fig.subplots()
    names = list(data.robot.angles)
    for i, joint in enumerate(names):
        x, y = _gapped(data.robot.frames, np.degrees(data.robot.angles[joint]))
        ax.plot(x, y, color=f"C{i % 10}", lw=1.2, label=joint)
    handles = ax.get_legend_handles_labels()[0] + mark_status(ax, data.stats)
    _frame_axis(ax, data.stats)
    ax.set_xlabel("frame")
    ax.set_ylabel("joint angle (degrees)")
    ax.set_title(f"{_title(data)}: robot joint angles (robot_joints.csv)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0),
              fontsize="small", borderaxespad=0, ncol=1 if len(handles) <= 16 else 2)


class Plot(NamedTuple):
    name: str  # file name without .png; key of FIGURE_SIZES
    draw: Callable
    available: Callable  # TrackData -> bool
    absent: str  # why it is left out when not available


PLOTS = (
    Plot("errors", draw_errors, lambda d: d.truth is not None,
         "no ground truth (--truth SEQUENCE_DIR): no error plot"),
    Plot("trajectories", draw_trajectories, lambda d: True, ""),
    Plot("timing", draw_timing, lambda d: True, ""),
    Plot("robot_joints", draw_robot_joints, lambda d: d.robot is not None,
         "no robot_joints.csv: no robot joint plot"),
)


def new_figure(name: str) -> Figure:
    # A bare Figure, not pyplot's: no global state, freed when dropped.
    return Figure(figsize=FIGURE_SIZES[name], layout="constrained")


def write_plot(plot: Plot, data: TrackData, out_dir: str, dpi: float) -> str:
    path = os.path.join(out_dir, plot.name + ".png")
    fig = new_figure(plot.name)
    plot.draw(fig, data)
    # No bbox_inches="tight": the file is exactly FIGURE_SIZES x dpi.
    fig.savefig(path, dpi=dpi)
    return path


def write_plots(data: TrackData, out_dir: str, dpi: float = DEFAULT_DPI) -> List[str]:
    """Saves every figure the data allows into out_dir (created); returns the paths."""
    os.makedirs(out_dir, exist_ok=True)
    return [write_plot(p, data, out_dir, dpi) for p in PLOTS if p.available(data)]


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"'{text}': expected a number > 0")
    return value


def error_line(program: str, error: Exception) -> str:
    """The one-line message for an input error, naming the file."""
    if isinstance(error, OSError) and error.filename:
        return f"{program}: error: {error.filename}: {error.strerror}"
    return f"{program}: error: {error}"


INPUT_ERRORS = (csv_files.CsvError, evaluate.InputError, OSError)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="PNG figures of a mimic-track output folder: errors.png (with --truth), "
                    "trajectories.png, timing.png, robot_joints.png (when robot_joints.csv "
                    "exists). Prints the paths written. Exit 0 ok, 2 bad input.",
        epilog="Example: plot.py build/tracks/seed_arm --truth build/sequences/seed_arm")
    parser.add_argument("track", metavar="TRACK_DIR",
                        help="tracker output: joints.csv, stats.csv, optionally robot_joints.csv")
    parser.add_argument("--truth", metavar="SEQUENCE_DIR",
                        help="sequence folder with ground_truth/joints.csv")
    parser.add_argument("-o", "--out", metavar="OUT_DIR",
                        help="where to write the PNGs (default: TRACK_DIR/plots)")
    parser.add_argument("--dpi", metavar="N", type=positive_number, default=DEFAULT_DPI,
                        help=f"pixels per inch (default {DEFAULT_DPI}); sizes in inches: " +
                             ", ".join(f"{k} {w:g}x{h:g}" for k, (w, h) in FIGURE_SIZES.items()))
    args = parser.parse_args(argv)
    out_dir = args.out if args.out is not None else os.path.join(args.track, "plots")
    try:
        data = load(args.track, args.truth)
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as error:
            raise evaluate.InputError(f"{out_dir}: cannot create: {error.strerror}") from None
        paths = write_plots(data, out_dir, args.dpi)
    except INPUT_ERRORS as error:
        print(error_line("plot", error), file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0

