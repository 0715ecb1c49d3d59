#!/usr/bin/python3
"""Tests of plot.py and report.py on a hand-made fixture, and end to end.

  test_plot_report.py --tmp DIR [--track PATH/mimic-track --synth PATH/mimic-synth
                      --data DATA_DIR] [unittest options, e.g. -v or a test name]

The fixture (written to a fresh folder under DIR, removed when every test
passed): a 30-frame tracker output of 3 joints whose estimate is the truth
plus a constant 1, 2 and 3 mm (so the error table is known exactly), frame 12
skipped (no joints.csv row), frames 20 and 21 lost, robot_joints.csv with 4
robot joints, and a sequence folder with ground truth and tiny 64x48 PNG
frames written with matplotlib. Every figure is checked to be a PNG of
exactly its figure size times the dpi (from the IHDR chunk) that is not a
single colour. With --track and --synth (and --data), an 8-frame seed_arm
sequence is generated, tracked with an overlay and reported on as well.
"""

import argparse
import os
import shutil
import subprocess
import sys
import unittest

import matplotlib

matplotlib.use("Agg")
import matplotlib.image  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output, read_text, png_size  # noqa: E402
import plot  # noqa: E402
import report  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
PLOT = os.path.join(HERE, "plot.py")
REPORT = os.path.join(HERE, "report.py")
PYTHON = sys.executable
TRACK = SYNTH = DATA = WORK = None  # set by main()
TIMEOUT_S = 120

FRAMES = 30
SKIPPED = (12,)
LOST = (20, 21)
JOINTS = ("shoulder", "elbow", "wrist")
OFFSET_MM = {"shoulder": (1, 0, 0), "elbow": (0, 2, 0), "wrist": (0, 0, 3)}
ROBOT_JOINTS = ("r2/left_shoulder_roll", "r2/left_shoulder_pitch", "r2/left_elbow",
                "r2/left_wrist_yaw")
WIDTH, HEIGHT, FOCAL = 64, 48, 100.0  # the fixture's frames and camera
STATS_HEADER = ("frame,status,timestamp,ms,ms_pyramid,ms_visibility,ms_solve,iterations,"
                "points,residual_rms,message")
# The error table report.md must hold: constant offsets, so mean = max = RMS.
TABLE_ROWS = (
    "| shoulder | 1.000 | 0.000000 | 1.000 | 1.000 | 0.567 | 0.003976 |",
    "| elbow | 2.000 | 0.000000 | 2.000 | 2.000 | 0.496 | 0.002582 |",
    "| wrist | 3.000 | 0.000000 | 3.000 | 3.000 | 0.552 | 0.009226 |",
)
PLOT_NAMES = ("errors", "trajectories", "timing", "robot_joints")


# ---- helpers ------------------------------------------------------------------


def pixels(size_in, dpi):
    return int(size_in[0] * dpi), int(size_in[1] * dpi)


def run(script, *args):
    return subprocess.run([PYTHON, script, *map(str, args)], capture_output=True, text=True,
                          timeout=TIMEOUT_S)




def write_text(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write(text)


def truth_position(joint, frame):
    """An arm moving a little (m), in view of the fixture's camera."""
    t = frame / FRAMES
    base = {"shoulder": (-0.20, -0.15, 1.50), "elbow": (-0.05, 0.05, 1.50),
            "wrist": (0.15, 0.10, 1.45)}[joint]
    k = JOINTS.index(joint) + 1
    return (base[0] + 0.03 * k * np.sin(2 * np.pi * t), base[1] + 0.02 * k * np.cos(2 * np.pi * t),
            base[2] + 0.01 * k * t)


def joints_rows(frames, position):
    lines = ["frame,joint,x,y,z,u,v"]
    for f in frames:
        for joint in JOINTS:
            x, y, z = position(joint, f)
            u, v = WIDTH / 2 + FOCAL * x / z, HEIGHT / 2 + FOCAL * y / z
            lines.append(f"{f},{joint},{x!r},{y!r},{z!r},{u:.4f},{v:.4f}")
    return "\n".join(lines) + "\n"


def estimate(joint, frame):
    return tuple(p + d * 1e-3 for p, d in zip(truth_position(joint, frame), OFFSET_MM[joint]))


def solve_ms(frame):
    return 4.0 + (frame % 5) * 0.5


def expected_medians():
    """What timing.py must report for the fixture: frames 1.. that are ok or lost."""
    tracked = [f for f in range(1, FRAMES) if f not in SKIPPED]
    solve = np.array([solve_ms(f) for f in tracked])
    return {"per frame": float(np.median(solve + 2.0)), "pyramid": 0.5,
            "visibility and point projection": 1.5, "solve": float(np.median(solve))}


def write_fixture(root):
    """A tracker output folder and its sequence; returns (track_dir, sequence_dir)."""
    track, seq = os.path.join(root, "track"), os.path.join(root, "seq")
    tracked = [f for f in range(FRAMES) if f not in SKIPPED]
    write_text(os.path.join(seq, "ground_truth", "joints.csv"),
               joints_rows(range(FRAMES), truth_position))
    write_text(os.path.join(seq, "sequence.yaml"),
               f'%YAML:1.0\n---\nname: fixture\nframes: {FRAMES}\n'
               f'frame_pattern: "frames/%06d.png"\n')
    os.makedirs(os.path.join(seq, "frames"))
    yy, xx = np.mgrid[0:HEIGHT, 0:WIDTH]
    for f in range(FRAMES):
        image = np.stack([xx / WIDTH, yy / HEIGHT, 0.5 + 0.4 * np.sin(xx / 5.0 + f)], axis=-1)
        matplotlib.image.imsave(os.path.join(seq, "frames", f"{f:06d}.png"), image)

    write_text(os.path.join(track, "joints.csv"), joints_rows(tracked, estimate))
    stats = [STATS_HEADER]
    for f in range(FRAMES):
        if f in SKIPPED:
            stats.append(f"{f},skipped,{f / 30!r},0.100,0,0,0,0,0,0,unreadable frame")
        elif f == 0:
            stats.append("0,ok,0,80.000,0,0,0,0,900,0,")
        else:
            status = "lost" if f in LOST else "ok"
            message = "residual RMS 35.2 above 30" if f in LOST else ""
            stats.append(f"{f},{status},{f / 30!r},{solve_ms(f) + 2.0:.3f},0.500,1.500,"
                         f"{solve_ms(f):.3f},{20 + f % 7},{900 - 3 * f},1.25,{message}")
    write_text(os.path.join(track, "stats.csv"), "\n".join(stats) + "\n")
    robot = ["frame,joint,angle"]
    for f in tracked:
        for i, joint in enumerate(ROBOT_JOINTS):
            robot.append(f"{f},{joint},{0.3 * (i + 1) * np.sin(2 * np.pi * f / FRAMES + i)!r}")
    write_text(os.path.join(track, "robot_joints.csv"), "\n".join(robot) + "\n")
    return track, seq


class FigureChecks(unittest.TestCase):
    """Assertions on written figures."""

    def assertSucceeded(self, result):
        self.assertEqual(result.returncode, 0, f"exit {result.returncode}{output(result)}")
        self.assertEqual(result.stderr, "", output(result))

    def assertFigure(self, path, size):
        """A PNG of exactly `size` pixels whose pixels are not all one colour."""
        self.assertTrue(os.path.isfile(path), f"{path} not written")
        self.assertEqual(png_size(path), size, path)
        image = matplotlib.image.imread(path)
        self.assertEqual(image.shape[:2], (size[1], size[0]), path)
        rgb = image[..., :3].reshape(-1, 3)
        self.assertGreater(float(np.var(rgb)), 1e-3, f"{path}: (nearly) a single colour")
        self.assertGreater(len(np.unique(rgb[::7], axis=0)), 10, f"{path}: too few colours")

    def assertPlots(self, out, names, dpi):
        for name in PLOT_NAMES:
            path = os.path.join(out, name + ".png")
            if name in names:
                self.assertFigure(path, pixels(plot.FIGURE_SIZES[name], dpi))
            else:
                self.assertFalse(os.path.exists(path), f"{path} written")

    def assertInputError(self, result, program, *fragments):
        """Exit 2, nothing on stdout, one line on stderr holding every fragment."""
        self.assertEqual(result.returncode, 2, f"exit {result.returncode}{output(result)}")
        self.assertEqual(result.stdout, "", output(result))
        lines = result.stderr.splitlines()
        self.assertEqual(len(lines), 1, output(result))
        self.assertTrue(lines[0].startswith(f"{program}: error: "), output(result))
        for fragment in fragments:
            self.assertIn(fragment, lines[0])


class FixtureTest(FigureChecks):
    @classmethod
    def setUpClass(cls):
        cls.root = os.path.join(WORK, "fixture")
        cls.track, cls.seq = write_fixture(cls.root)
        cls.cases = 0

    def case_dir(self):
        FixtureTest.cases += 1
        path = os.path.join(WORK, f"case{FixtureTest.cases}")
        os.makedirs(path)
        return path

    def track_copy(self, without=(), overlay=False):
        """A copy of the fixture's tracker output, less the files `without`."""
        track = os.path.join(self.case_dir(), "track")
        shutil.copytree(self.track, track)
        for name in without:
            os.remove(os.path.join(track, name))
        if overlay:
            # Magenta frames with a grey stripe, recognisable in the strip.
            os.makedirs(os.path.join(track, "overlay"))
            image = np.zeros((HEIGHT, WIDTH, 3))
            image[..., 0] = image[..., 2] = 1.0
            image[:, 20:30] = 0.5
            for f in range(FRAMES):
                matplotlib.image.imsave(os.path.join(track, "overlay", f"{f:06d}.png"), image)
        return track

    # ---- plot.py ------------------------------------------------------------

    def test_plot_with_truth(self):
        out = os.path.join(self.case_dir(), "plots")
        result = run(PLOT, self.track, "--truth", self.seq, "-o", out, "--dpi", 50)
        self.assertSucceeded(result)
        self.assertEqual(result.stdout.splitlines(),
                         [os.path.join(out, n + ".png") for n in PLOT_NAMES])
        self.assertPlots(out, PLOT_NAMES, 50)

    def test_plot_without_truth_default_folder_and_dpi(self):
        track = self.track_copy()
        result = run(PLOT, track)
        self.assertSucceeded(result)
        out = os.path.join(track, "plots")
        names = ("trajectories", "timing", "robot_joints")
        self.assertEqual(result.stdout.splitlines(), [os.path.join(out, n + ".png") for n in names])
        self.assertPlots(out, names, plot.DEFAULT_DPI)
        self.assertEqual(png_size(os.path.join(out, "timing.png")),
                         (int(10 * plot.DEFAULT_DPI), int(6.5 * plot.DEFAULT_DPI)))

    def test_plot_without_robot_joints(self):
        track = self.track_copy(without=("robot_joints.csv",))
        out = os.path.join(track, "figures")
        self.assertSucceeded(run(PLOT, track, "--truth", self.seq, "-o", out, "--dpi", 30))
        self.assertPlots(out, ("errors", "trajectories", "timing"), 30)

    def test_plot_bad_input(self):
        bad_stats = self.track_copy()
        text = read_text(os.path.join(bad_stats, "stats.csv")).replace("5,ok,", "5,fine,")
        write_text(os.path.join(bad_stats, "stats.csv"), text)
        bad_robot = self.track_copy()
        write_text(os.path.join(bad_robot, "robot_joints.csv"), "frame,joint,degrees\n0,a,1\n")
        nan_joints = self.track_copy()
        text = read_text(os.path.join(nan_joints, "joints.csv"))
        write_text(os.path.join(nan_joints, "joints.csv"), text.replace(",1.5,", ",nan,", 1))
        no_truth = self.case_dir()
        other_joints = os.path.join(self.case_dir(), "seq")
        write_text(os.path.join(other_joints, "ground_truth", "joints.csv"),
                   read_text(os.path.join(self.seq, "ground_truth", "joints.csv"))
                   .replace(",wrist,", ",hand,"))
        cases = {
            "no joints.csv": ([self.track_copy(without=("joints.csv",))], ("joints.csv",)),
            "no stats.csv": ([self.track_copy(without=("stats.csv",))], ("stats.csv",)),
            "bad status": ([bad_stats], ("stats.csv", "'fine'")),
            "bad robot_joints.csv": ([bad_robot], ("robot_joints.csv", "'angle'")),
            "not finite": ([nan_joints], ("joints.csv", "not finite")),
            "no ground truth": ([self.track, "--truth", no_truth],
                                (os.path.join("ground_truth", "joints.csv"),)),
            "other joints": ([self.track, "--truth", other_joints], ("joints differ", "hand")),
            "no such folder": ([os.path.join(no_truth, "absent")], ("absent", "joints.csv")),
        }
        for name, (args, fragments) in cases.items():
            with self.subTest(name):
                out = os.path.join(self.case_dir(), "out")
                self.assertInputError(run(PLOT, *args, "-o", out), "plot", *fragments)
                self.assertFalse(os.path.exists(out), "output folder made on bad input")

    def test_plot_bad_command_line(self):
        for args in ([], [self.track, "--dpi", "0"], [self.track, "--bogus"]):
            with self.subTest(args):
                self.assertEqual(run(PLOT, *args).returncode, 2)

    def test_help(self):
        for script, options in ((PLOT, ("--truth", "-o", "--dpi")),
                                (REPORT, ("--truth", "-o", "--frames", "--frames-dir"))):
            with self.subTest(script):
                result = run(script, "--help")
                self.assertSucceeded(result)
                for option in options:
                    self.assertIn(option, result.stdout)

    # ---- report.py ----------------------------------------------------------

    def test_report_with_truth(self):
        out = os.path.join(self.case_dir(), "report")
        dpi = 40
        result = run(REPORT, self.track, "--truth", self.seq, "-o", out, "--dpi", dpi)
        self.assertSucceeded(result)
        files = ["report.md"] + [n + ".png" for n in PLOT_NAMES] + ["strip.png", "report.png"]
        self.assertEqual(result.stdout.splitlines(), [os.path.join(out, f) for f in files])
        self.assertPlots(out, PLOT_NAMES, dpi)
        self.assertFigure(os.path.join(out, "strip.png"), pixels(report.STRIP_SIZE, dpi))
        self.assertFigure(os.path.join(out, "report.png"), pixels(report.SHEET_SIZE, dpi))

        md = read_text(os.path.join(out, "report.md"))
        for row in TABLE_ROWS:
            self.assertIn(row, md)
        self.assertIn(f"frames: {FRAMES - len(SKIPPED)} evaluated of {FRAMES} in the ground "
                      f"truth, 0 missing, {len(SKIPPED)} skipped; {len(LOST)} lost", md)
        for step, value in expected_medians().items():
            self.assertIn(f"| {step} | {value:.2f} |", md)
        self.assertIn(f"{FRAMES} frames in stats.csv: {FRAMES - 3} ok, 2 lost, 1 skipped", md)
        self.assertIn("frame 20 lost: residual RMS 35.2 above 30", md)
        for f in files[1:]:
            self.assertIn(f"]({f})", md)
        # 6 evenly spaced of the 29 frames with a joints.csv row and an image.
        self.assertIn("Frames 0, 6, 11, 18, 23, 29: the sequence's frames", md)
        # The sequence's frames, not an overlay: no magenta in the strip.
        self.assertFalse(self.has_magenta(os.path.join(out, "strip.png")))

    def test_report_overlay_and_frames(self):
        track = self.track_copy(overlay=True)
        out = os.path.join(self.case_dir(), "r")
        result = run(REPORT, track, "--truth", self.seq, "-o", out, "--frames", "3,5,21",
                     "--dpi", 30)
        self.assertSucceeded(result)
        md = read_text(os.path.join(out, "report.md"))
        self.assertIn("Frames 3, 5, 21: the tracker's overlay images", md)
        strip = os.path.join(out, "strip.png")
        self.assertFigure(strip, pixels(report.STRIP_SIZE, 30))
        self.assertTrue(self.has_magenta(strip), "the overlay images are not in the strip")

    def test_report_without_truth(self):
        track = self.track_copy(without=("robot_joints.csv",))
        result = run(REPORT, track, "--dpi", 30)
        self.assertSucceeded(result)
        out = os.path.join(track, "report")
        md = read_text(os.path.join(out, "report.md"))
        self.assertIn("No ground truth", md)
        self.assertIn("No frames to show", md)
        self.assertNotIn("(errors.png)", md)
        self.assertNotIn("(strip.png)", md)
        self.assertIn("(report.png)", md)
        self.assertPlots(out, ("trajectories", "timing"), 30)
        self.assertFalse(os.path.exists(os.path.join(out, "strip.png")))
        self.assertFigure(os.path.join(out, "report.png"), pixels(report.SHEET_SIZE, 30))

        # The sequence's frames from --frames-dir instead.
        out = os.path.join(self.case_dir(), "r")
        result = run(REPORT, track, "--frames-dir", os.path.join(self.seq, "frames"), "-o", out,
                     "--dpi", 30)
        self.assertSucceeded(result)
        self.assertFigure(os.path.join(out, "strip.png"), pixels(report.STRIP_SIZE, 30))
        self.assertIn("(strip.png)", read_text(os.path.join(out, "report.md")))

    def test_report_bad_input(self):
        bad_stats = self.track_copy()
        write_text(os.path.join(bad_stats, "stats.csv"), "frame,state\n0,ok\n")
        empty = self.case_dir()
        holes = os.path.join(self.case_dir(), "seq")
        shutil.copytree(self.seq, holes)
        os.remove(os.path.join(holes, "frames", "000005.png"))
        cases = {
            "no joints.csv": ([self.track_copy(without=("joints.csv",))], ("joints.csv",)),
            "bad stats header": ([bad_stats], ("stats.csv", "'state'")),
            "no ground truth": ([self.track, "--truth", empty], ("ground_truth",)),
            "frame without a row": ([self.track, "--truth", self.seq, "--frames", "0,12"],
                                    ("joints.csv", "frame 12")),
            "frame not tracked": ([self.track, "--truth", self.seq, "--frames", "99"],
                                  ("joints.csv", "frame 99")),
            "frame without an image": ([self.track, "--truth", holes, "--frames", "4,5"],
                                       ("000005.png", "no such image")),
            "empty frames folder": ([self.track, "--frames-dir", empty], (empty, "no image")),
            "overlay frame missing": ([self.track_copy(overlay=True), "--frames", "1,40"],
                                      ("000040.png", "no such image")),
        }
        for name, (args, fragments) in cases.items():
            with self.subTest(name):
                out = os.path.join(self.case_dir(), "out")
                self.assertInputError(run(REPORT, *args, "-o", out), "report", *fragments)
                self.assertFalse(os.path.exists(out), "output folder made on bad input")
        for frames in ("1,x", "1,1", ",".join(str(i) for i in range(13))):
            with self.subTest(frames=frames):
                self.assertEqual(run(REPORT, self.track, "--frames", frames).returncode, 2)

    # ---- helpers ------------------------------------------------------------

    def test_evenly_spaced(self):
        self.assertEqual(report.evenly_spaced(list(range(11))), [0, 2, 4, 6, 8, 10])
        self.assertEqual(report.evenly_spaced([3, 9]), [3, 9])
        self.assertEqual(report.evenly_spaced([]), [])

    def test_gapped(self):
        x, y = plot._gapped(np.array([0, 1, 3]), np.array([1.0, 2.0, 3.0]))
        np.testing.assert_array_equal(x, [0, 1, np.nan, 3])
        np.testing.assert_array_equal(y, [1, 2, np.nan, 3])

    @staticmethod
    def has_magenta(path):
        rgb = matplotlib.image.imread(path)[..., :3]
        return bool(np.any((rgb[..., 0] > 0.95) & (rgb[..., 1] < 0.05) & (rgb[..., 2] > 0.95)))


class EndToEndTest(FigureChecks):
    """mimic-synth -> mimic-track --overlay -> report.py on an 8-frame seed_arm."""

    def setUp(self):
        if TRACK is None:
            self.skipTest("needs --track and --synth")

    def test_report_on_a_tracked_sequence(self):
        seq, out = os.path.join(WORK, "e2e", "seq"), os.path.join(WORK, "e2e", "track")
        for command in ([SYNTH, os.path.join(DATA, "scenarios", "seed_arm.yaml"), "-o", seq,
                         "--frames", "8", "--quiet"],
                        [TRACK, seq, "-o", out, "--overlay", os.path.join(out, "overlay") + "/",
                         "--quiet"]):
            result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S)
            self.assertEqual(result.returncode, 0, f"{command}{output(result)}")
        result = run(REPORT, out, "--truth", seq)
        self.assertSucceeded(result)
        folder = os.path.join(out, "report")
        dpi = plot.DEFAULT_DPI
        self.assertPlots(folder, ("errors", "trajectories", "timing"), dpi)
        self.assertFigure(os.path.join(folder, "strip.png"), pixels(report.STRIP_SIZE, dpi))
        self.assertFigure(os.path.join(folder, "report.png"), pixels(report.SHEET_SIZE, dpi))
        md = read_text(os.path.join(folder, "report.md"))
        for joint in ("shoulder", "elbow", "wrist"):
            self.assertRegex(md, rf"\| {joint} \| \d+\.\d{{3}} \|")
        self.assertIn("frames: 8 evaluated of 8 in the ground truth", md)
        self.assertIn("Frames 0, 1, 3, 4, 6, 7: the tracker's overlay images", md)
        self.assertIn("| per frame |", md)


def main():
    global TRACK, SYNTH, DATA, WORK
    parser = argparse.ArgumentParser(description="Tests of plot.py and report.py.",
                                     epilog="Further arguments go to unittest "
                                            "(e.g. -v, a test name).")
    parser.add_argument("--tmp", required=True, metavar="DIR", help="where to write test files")
    parser.add_argument("--track", metavar="PATH", help="the mimic-track binary (end to end)")
    parser.add_argument("--synth", metavar="PATH", help="the mimic-synth binary (end to end)")
    parser.add_argument("--data", metavar="DIR", help="the project's data/ folder "
                                                      "(default: ../data beside this script)")
    args, rest = parser.parse_known_args()
    if bool(args.track) != bool(args.synth):
        parser.error("--track and --synth go together")
    if args.track:
        TRACK, SYNTH = os.path.abspath(args.track), os.path.abspath(args.synth)
        DATA = os.path.abspath(args.data or os.path.join(HERE, "..", "data"))
        for option, path in (("--track", TRACK), ("--synth", SYNTH)):
            if not os.access(path, os.X_OK):
                parser.error(f"{option} {path}: not an executable")
        if not os.path.isfile(os.path.join(DATA, "scenarios", "seed_arm.yaml")):
            parser.error(f"--data {DATA}: has no scenarios/seed_arm.yaml")
    WORK = cli_testing.make_work_dir(args.tmp)
    return cli_testing.run_unittests(WORK, rest)


if __name__ == "__main__":
    sys.exit(main())
