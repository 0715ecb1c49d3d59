"""A one-page report of a tracker run: report.md and report.png.

Writes into OUT_DIR (default TRACK_DIR/report):

  report.md     Markdown: the frame counts, the accuracy table of evaluate.py
                (with --truth), the timing summary of timing.py (median ms per
                frame and per step over the tracked frames, frame 0 left out),
                the strip of frames and the plots of plot.py, as image links
  strip.png     6 frames in a row (STRIP_SIZE inches x --dpi), evenly spaced
                over the run or the ones --frames names: the tracker's own
                overlay images when TRACK_DIR/overlay/ holds PNGs (what
                mimic-track --overlay TRACK_DIR/overlay/ writes), otherwise the
                sequence's frames with the estimated joints (joints.csv u,v)
                and the bones between consecutive joints drawn on them
  report.png    one sheet (SHEET_SIZE inches x --dpi): the tables as text, the
                strip and the plots
  errors.png, trajectories.png, timing.png, robot_joints.png   as plot.py writes them

  report.py build/tracks/seed_arm --truth build/sequences/seed_arm
  report.py out/track --truth out/seq --frames 0,50,100,150,200,250 -o /tmp/report
  report.py out/track --frames-dir out/seq/frames      # no ground truth: no error table

The sequence's frames are SEQUENCE_DIR/frames/%06d.png (or the frame_pattern
of SEQUENCE_DIR/sequence.yaml) with --truth, or FRAMES_DIR/%06d.png with
--frames-dir. Without overlay images or frames the strip is left out (said
in report.md). Prints the path of each file written. Exit status 0, or 2 on
bad input (one line on stderr naming the file) or a bad command line.
"""

import argparse
import os
import re
import sys
from typing import List, NamedTuple, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.image  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
import numpy as np  # noqa: E402

from . import csv_files, evaluate, plot, timing, yaml_files  # noqa: E402

STRIP_SIZE = (12.0, 2.2)  # inches
SHEET_SIZE = (16.0, 19.0)  # inches
STRIP_FRAMES = 6
MAX_STRIP_FRAMES = 12
DEFAULT_FRAME_PATTERN = "frames/%06d.png"
OVERLAY_NAME = re.compile(r"^(\d+)\.png$")
STEP_NAMES = (("ms", "per frame"), ("ms_pyramid", "pyramid"),
              ("ms_visibility", "visibility and point projection"), ("ms_solve", "solve"))
MAX_LISTED = 5


class StripFrame(NamedTuple):
    frame: int
    image: str  # path of the PNG
    status: str  # from stats.csv ("" when it has no row for the frame)


class Strip(NamedTuple):
    source: str  # "overlay" (the tracker's drawings) or "frames" (joints drawn here)
    frames: List[StripFrame]


class Timing(NamedTuple):
    medians: Optional[dict]  # step column -> median ms; None when not computable
    tracked: int
    note: str  # why not, when medians is None


def parse_frames(text: str) -> List[int]:
    """--frames N,N,...: distinct whole numbers >= 0, at most MAX_STRIP_FRAMES."""
    frames = []
    for part in text.split(","):
        part = part.strip()
        if not part.isdigit():
            raise argparse.ArgumentTypeError(f"'{text}': expected frame numbers N,N,... "
                                             f"(whole numbers >= 0)")
        frames.append(int(part))
    if len(set(frames)) != len(frames):
        raise argparse.ArgumentTypeError(f"'{text}': a frame appears twice")
    if len(frames) > MAX_STRIP_FRAMES:
        raise argparse.ArgumentTypeError(f"'{text}': at most {MAX_STRIP_FRAMES} frames")
    return frames


def evenly_spaced(available: List[int], count: int = STRIP_FRAMES) -> List[int]:
    """`count` of the sorted frame numbers `available`, first and last included."""
    if len(available) <= count:
        return list(available)
    index = np.round(np.linspace(0, len(available) - 1, count)).astype(int)
    return [available[i] for i in index]


def frame_pattern(sequence_dir: str) -> str:
    """The sequence's frame path pattern: sequence.yaml's frame_pattern, else frames/%06d.png."""
    pattern = DEFAULT_FRAME_PATTERN
    try:
        given = yaml_files.load(os.path.join(sequence_dir, "sequence.yaml")).get("frame_pattern")
        if isinstance(given, str) and given:
            pattern = given
    except (OSError, yaml_files.YamlError):
        pass  # no readable sequence.yaml: the default layout
    return os.path.join(sequence_dir, pattern)


def _status_of(data: plot.TrackData) -> dict:
    return {int(f): s for f, s in zip(data.stats.frames, data.stats["status"])}


def choose_strip(data: plot.TrackData, frames: Optional[List[int]] = None,
                 frames_dir: Optional[str] = None) -> Optional[Strip]:
    """The strip's frames: overlay images if TRACK_DIR/overlay/ has PNGs, else the
    sequence's frames (frames_dir, or the truth's); None when there are none.
    Raises evaluate.InputError when a frame --frames names has no image."""
    status = _status_of(data)
    overlay_dir = os.path.join(data.track_dir, "overlay")
    overlays = {}
    if os.path.isdir(overlay_dir):
        for name in os.listdir(overlay_dir):
            match = OVERLAY_NAME.match(name)
            if match:
                overlays[int(match.group(1))] = os.path.join(overlay_dir, name)
    if overlays:
        source, images = "overlay", overlays
        pattern = os.path.join(overlay_dir, "%06d.png")
    else:
        if frames_dir is not None:
            pattern = os.path.join(frames_dir, "%06d.png")
        elif data.truth_dir is not None:
            pattern = frame_pattern(data.truth_dir)
        else:
            return None
        columns = next(iter(data.joints.columns.values()))
        if "u" not in columns or "v" not in columns:
            raise evaluate.InputError(f"{os.path.join(data.track_dir, 'joints.csv')}: no u,v "
                                      f"columns to draw the joints with")
        source = "frames"
        wanted = frames if frames is not None else [int(f) for f in data.joints.frames]
        images = {f: pattern % f for f in wanted if os.path.isfile(pattern % f)}
        if frames is not None:
            known = set(int(f) for f in data.joints.frames)
            for f in frames:
                if f not in known:
                    raise evaluate.InputError(f"{os.path.join(data.track_dir, 'joints.csv')}: "
                                              f"no row for frame {f} (--frames)")
        if not images and frames_dir is not None:
            raise evaluate.InputError(f"{frames_dir}: no image %06d.png of a frame in "
                                      f"{os.path.join(data.track_dir, 'joints.csv')}")
    if frames is not None:
        for f in frames:
            if f not in images:
                raise evaluate.InputError(f"{pattern % f}: no such image (--frames {f})")
        chosen = list(frames)
    else:
        chosen = evenly_spaced(sorted(images))
    if not chosen:
        return None
    return Strip(source, [StripFrame(f, images[f], status.get(f, "")) for f in chosen])


def read_image(path: str) -> np.ndarray:
    try:
        return matplotlib.image.imread(path)
    except OSError:
        raise
    except Exception as error:  # Pillow's and matplotlib's many ways of saying "not a PNG"
        raise evaluate.InputError(f"{path}: cannot read the image ({error})") from None


def draw_strip(fig, data: plot.TrackData, strip: Strip, title: bool = True) -> None:
    """The strip's frames in one row; joints and bones drawn on sequence frames."""
    axes = np.atleast_1d(fig.subplots(1, len(strip.frames)))
    names = list(data.joints.positions)
    colors = plot.joint_colors(names)
    rows = {int(f): i for i, f in enumerate(data.joints.frames)}
    for ax, item in zip(axes, strip.frames):
        image = read_image(item.image)
        grey = image.ndim == 2
        ax.imshow(image, cmap="gray" if grey else None, vmin=0 if grey else None,
                  vmax=(1 if image.dtype.kind == "f" else 255) if grey else None,
                  interpolation="antialiased")
        if strip.source == "frames" and item.frame in rows:
            r = rows[item.frame]
            u = [data.joints.columns[j]["u"][r] for j in names]
            v = [data.joints.columns[j]["v"][r] for j in names]
            ax.plot(u, v, color="white", lw=3.0, solid_capstyle="round")
            ax.plot(u, v, color="black", lw=1.2, solid_capstyle="round")
            for j, x, y in zip(names, u, v):
                ax.plot(x, y, "o", ms=5, color=colors[j], mec="white", mew=0.8)
        label = f"frame {item.frame}"
        if item.status in ("lost", "skipped"):
            label += f" ({item.status})"
        ax.set_title(label, fontsize="medium",
                     color=plot.LOST_COLOR if item.status == "lost" else "black")
        ax.set_xticks([])
        ax.set_yticks([])
    if strip.source == "frames":
        handles = [Line2D([], [], ls="none", marker="o", ms=6, color=colors[j], mec="white",
                          label=j) for j in names]
        handles.append(Line2D([], [], color="black", lw=1.2, label="bones"))
        fig.legend(handles=handles, loc="upper right", ncol=len(handles), frameon=False,
                   fontsize="small", borderaxespad=0.3)
    if title:
        what = ("the tracker's overlay (mimic-track --overlay)" if strip.source == "overlay"
                else "estimated joints (joints.csv u,v) on the sequence's frames")
        fig.suptitle(f"{plot._title(data)}: {what}", x=0.01, ha="left", fontsize="large")


def timing_summary(data: plot.TrackData) -> Timing:
    try:
        medians, tracked = timing.run_medians(data.stats.path)
        return Timing(medians, tracked, "")
    except csv_files.CsvError as error:
        return Timing(None, 0, str(error))
    except KeyError as error:
        return Timing(None, 0, f"{data.stats.path}: no column {error}")


def frame_counts(data: plot.TrackData) -> str:
    statuses = list(data.stats["status"])
    parts = [f"{statuses.count(s)} {s}" for s in csv_files.STATUSES
             if s in ("ok", "lost", "skipped") or statuses.count(s)]
    return f"{len(statuses)} frames in stats.csv: " + ", ".join(parts)


def status_notes(data: plot.TrackData) -> List[str]:
    """One line per lost or skipped frame (the first few), with stats.csv's message."""
    lines = []
    messages = data.stats.text.get("message", [""] * len(data.stats))
    marked = [(int(f), s, m) for f, s, m in zip(data.stats.frames, data.stats["status"], messages)
              if s != "ok"]
    for f, s, m in marked[:MAX_LISTED]:
        lines.append(f"frame {f} {s}" + (f": {m}" if m else ""))
    if len(marked) > MAX_LISTED:
        lines.append(f"... and {len(marked) - MAX_LISTED} more")
    return lines


def timing_text(t: Timing) -> str:
    if t.medians is None:
        return f"no timing: {t.note}"
    width = max(len(name) for _, name in STEP_NAMES)
    lines = [f"{'median ms':>{width + 11}}"]
    lines += [f"{name:<{width}}  {t.medians[c]:9.2f}" for c, name in STEP_NAMES]
    lines.append(f"over {t.tracked} tracked frames (ok or lost), frame 0 left out")
    return "\n".join(lines)


def timing_markdown(t: Timing) -> str:
    if t.medians is None:
        return f"No timing: {t.note}\n"
    lines = ["| step | median (ms) |", "|---|---:|"]
    lines += [f"| {name} | {t.medians[c]:.2f} |" for c, name in STEP_NAMES]
    lines += ["", f"Medians over the {t.tracked} tracked frames (status ok or lost; frame 0, "
                  f"the initialisation, left out), as timing.py computes them."]
    return "\n".join(lines) + "\n"


def write_markdown(path: str, data: plot.TrackData, evaluation, t: Timing,
                   strip: Optional[Strip], plots: List[str]) -> None:
    name = plot._title(data)
    lines = [f"# mimic tracking report: {name}", "",
             f"Tracker output `{data.track_dir}`" +
             (f", ground truth `{data.truth_dir}`." if data.truth_dir else ", no ground truth."),
             "", frame_counts(data) + "."]
    notes = status_notes(data)
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    lines += ["", "## Accuracy", ""]
    if evaluation is not None:
        lines += ["3-D joint position error over the tracked frames (evaluate.py):", "",
                  evaluate.format_markdown(evaluation).rstrip("\n")]
    else:
        lines.append("No ground truth (`--truth SEQUENCE_DIR`): no error table.")
    lines += ["", "## Speed", "", timing_markdown(t).rstrip("\n"), "", "## Frames", ""]
    if strip is not None:
        what = ("the tracker's overlay images" if strip.source == "overlay"
                else "the sequence's frames with the estimated joints drawn on them")
        frames = ", ".join(str(f.frame) for f in strip.frames)
        lines += [f"Frames {frames}: {what}.", "", "![frames](strip.png)"]
    else:
        lines.append("No frames to show: track with `--overlay TRACK_DIR/overlay/`, or give "
                     "`--truth` or `--frames-dir`.")
    lines += ["", "## Plots", ""]
    for p in plot.PLOTS:
        file = p.name + ".png"
        if any(os.path.basename(q) == file for q in plots):
            lines += [f"![{p.name}]({file})", ""]
        else:
            lines += [f"{p.absent[0].upper()}{p.absent[1:]}.", ""]
    lines += ["The whole page as one image: [report.png](report.png)", ""]
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write("\n".join(lines))


def _note(fig, text: str) -> None:
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize="large", color="0.4")


def write_sheet(path: str, data: plot.TrackData, evaluation, t: Timing,
                strip: Optional[Strip], dpi: float) -> None:
    """report.png: header and tables, the strip, and the 2x2 plots, SHEET_SIZE inches."""
    fig = Figure(figsize=SHEET_SIZE, layout="constrained")
    top, middle, bottom = fig.subfigures(3, 1, height_ratios=[2.9, 2.7, 13.4])

    # The error table is about 120 characters wide (depth and across at its end).
    left, right = top.subfigures(1, 2, width_ratios=[1.4, 1.0])
    header = f"mimic tracking report: {plot._title(data)}"
    left.text(0.01, 0.97, header, fontsize=16, weight="bold", va="top")
    source = (f"track {data.track_dir}\ntruth {data.truth_dir}" if data.truth_dir
              else f"track {data.track_dir}\nno ground truth")
    left.text(0.01, 0.80, source + "\n" + frame_counts(data), fontsize=9, va="top",
              family="monospace")
    table = (evaluate.format_plain(evaluation) if evaluation is not None
             else "no ground truth (--truth): no error table")
    left.text(0.01, 0.52, "3-D joint position error\n" + table, fontsize=8, va="top",
              family="monospace")
    notes = status_notes(data)
    right.text(0.02, 0.80, "speed\n" + timing_text(t) +
               ("\n\n" + "\n".join(notes) if notes else ""), fontsize=9, va="top",
               family="monospace")

    if strip is not None:
        draw_strip(middle, data, strip)
    else:
        _note(middle, "no frames: track with --overlay TRACK_DIR/overlay/, or give --truth "
                      "or --frames-dir")

    cells = bottom.subfigures(2, 2, wspace=0.02, hspace=0.02).ravel()
    for cell, p in zip(cells, plot.PLOTS):
        if p.available(data):
            p.draw(cell, data)
        else:
            _note(cell, p.absent)
    fig.savefig(path, dpi=dpi)


def write_report(data: plot.TrackData, out_dir: str, dpi: float = plot.DEFAULT_DPI,
                 frames: Optional[List[int]] = None,
                 frames_dir: Optional[str] = None) -> List[str]:
    """Writes everything into out_dir; returns the paths written. Raises the
    errors plot.INPUT_ERRORS lists."""
    evaluation = (evaluate.evaluate(data.track_dir, data.truth_dir)
                  if data.truth_dir is not None else None)
    t = timing_summary(data)
    strip = choose_strip(data, frames, frames_dir)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as error:
        raise evaluate.InputError(f"{out_dir}: cannot create: {error.strerror}") from None
    paths = plot.write_plots(data, out_dir, dpi)
    if strip is not None:
        fig = Figure(figsize=STRIP_SIZE, layout="constrained")
        draw_strip(fig, data, strip)
        paths.append(os.path.join(out_dir, "strip.png"))
        fig.savefig(paths[-1], dpi=dpi)
    sheet = os.path.join(out_dir, "report.png")
    write_sheet(sheet, data, evaluation, t, strip, dpi)
    markdown = os.path.join(out_dir, "report.md")
    write_markdown(markdown, data, evaluation, t, strip, paths)
    return [markdown] + paths + [sheet]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="One-page report of a mimic-track output folder: report.md (error table "
                    "with --truth, timing, frames, plots), strip.png, report.png and the plots "
                    "of plot.py. Prints the paths written. Exit 0 ok, 2 bad input.",
        epilog="Example: report.py build/tracks/seed_arm --truth build/sequences/seed_arm")
    parser.add_argument("track", metavar="TRACK_DIR",
                        help="tracker output: joints.csv, stats.csv, optionally "
                             "robot_joints.csv and overlay/*.png")
    parser.add_argument("--truth", metavar="SEQUENCE_DIR",
                        help="sequence folder: ground_truth/joints.csv and frames/")
    parser.add_argument("-o", "--out", metavar="OUT_DIR",
                        help="where to write (default: TRACK_DIR/report)")
    parser.add_argument("--frames", metavar="N,N,...", type=parse_frames,
                        help=f"the strip's frames (default: {STRIP_FRAMES} evenly spaced)")
    parser.add_argument("--frames-dir", metavar="DIR",
                        help="the sequence's frames, DIR/%%06d.png, when there is no "
                             "TRACK_DIR/overlay/ (default: from --truth)")
    parser.add_argument("--dpi", metavar="N", type=plot.positive_number,
                        default=plot.DEFAULT_DPI,
                        help=f"pixels per inch (default {plot.DEFAULT_DPI}); strip "
                             f"{STRIP_SIZE[0]:g}x{STRIP_SIZE[1]:g} in, sheet "
                             f"{SHEET_SIZE[0]:g}x{SHEET_SIZE[1]:g} in")
    args = parser.parse_args(argv)
    out_dir = args.out if args.out is not None else os.path.join(args.track, "report")
    try:
        data = plot.load(args.track, args.truth)
        paths = write_report(data, out_dir, args.dpi, args.frames, args.frames_dir)
    except plot.INPUT_ERRORS as error:
        print(plot.error_line("report", error), file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0

