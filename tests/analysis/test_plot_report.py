"""Tests of plot.py and report.py (mimic_analysis/plot.py, report.py) on a hand-made
fixture, and end to end.

The fixture (written once for the module into pytest's temporary folder): a
30-frame tracker output of 3 joints whose estimate is the truth plus a
constant 1, 2 and 3 mm (so the error table is known exactly), frame 12
skipped (no joints.csv row), frames 20 and 21 lost, robot_joints.csv with 4
robot joints, and a sequence folder with ground truth and tiny 64x48 PNG
frames written with matplotlib. Every figure is checked to be a PNG of
exactly its figure size times the dpi (from the IHDR chunk) that is not a
single colour. With --mimic-track and --mimic-synth, an 8-frame seed_arm
sequence is generated, tracked with an overlay and reported on as well.
"""

import itertools
import os
import re
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from harness import case, output, read_text, run, write_text  # noqa: E402
from mimic_analysis import plot, report  # noqa: E402
from mimic_analysis.png import png_size  # noqa: E402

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


def run_script(script, *args):
    """/usr/bin/python3 SCRIPT ARGS: the command as users run it."""
    return run(sys.executable, script, *args)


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


@pytest.fixture(scope="module")
def fixture_folders(tmp_path_factory):
    """(track_dir, sequence_dir) of the fixture, written once for the module."""
    return write_fixture(str(tmp_path_factory.mktemp("fixture")))


class FigureChecks:
    """Assertions on written figures."""

    def assert_succeeded(self, result):
        assert result.returncode == 0, f"exit {result.returncode}{output(result)}"
        assert result.stderr == "", output(result)

    def assert_figure(self, path, size):
        """A PNG of exactly `size` pixels whose pixels are not all one colour."""
        assert os.path.isfile(path), f"{path} not written"
        assert png_size(path) == size, path
        image = matplotlib.image.imread(path)
        assert image.shape[:2] == (size[1], size[0]), path
        rgb = image[..., :3].reshape(-1, 3)
        assert float(np.var(rgb)) > 1e-3, f"{path}: (nearly) a single colour"
        assert len(np.unique(rgb[::7], axis=0)) > 10, f"{path}: too few colours"

    def assert_plots(self, out, names, dpi):
        for name in PLOT_NAMES:
            path = os.path.join(out, name + ".png")
            if name in names:
                self.assert_figure(path, pixels(plot.FIGURE_SIZES[name], dpi))
            else:
                assert not os.path.exists(path), f"{path} written"

    def assert_input_error(self, result, program, *fragments):
        """Exit 2, nothing on stdout, one line on stderr holding every fragment."""
        assert result.returncode == 2, f"exit {result.returncode}{output(result)}"
        assert result.stdout == "", output(result)
        lines = result.stderr.splitlines()
        assert len(lines) == 1, output(result)
        assert lines[0].startswith(f"{program}: error: "), output(result)
        for fragment in fragments:
            assert fragment in lines[0]


class FixtureTest(FigureChecks):
    @pytest.fixture(autouse=True)
    def given(self, fixture_folders, analysis_scripts, tmp_path):
        """The fixture, the scripts under test, and this test's folder."""
        self.track, self.seq = fixture_folders
        self.plot_py = os.path.join(analysis_scripts, "plot.py")
        self.report_py = os.path.join(analysis_scripts, "report.py")
        self.tmp_path, self.cases = tmp_path, itertools.count(1)

    def case_dir(self):
        """A new empty folder of this test's own."""
        path = os.path.join(self.tmp_path, f"case{next(self.cases)}")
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
        result = run_script(self.plot_py, self.track, "--truth", self.seq, "-o", out, "--dpi", 50)
        self.assert_succeeded(result)
        assert result.stdout.splitlines() == [os.path.join(out, n + ".png") for n in PLOT_NAMES]
        self.assert_plots(out, PLOT_NAMES, 50)

    def test_plot_without_truth_default_folder_and_dpi(self):
        track = self.track_copy()
        result = run_script(self.plot_py, track)
        self.assert_succeeded(result)
        out = os.path.join(track, "plots")
        names = ("trajectories", "timing", "robot_joints")
        assert result.stdout.splitlines() == [os.path.join(out, n + ".png") for n in names]
        self.assert_plots(out, names, plot.DEFAULT_DPI)
        assert png_size(os.path.join(out, "timing.png")) == \
            (int(10 * plot.DEFAULT_DPI), int(6.5 * plot.DEFAULT_DPI))

    def test_plot_without_robot_joints(self):
        track = self.track_copy(without=("robot_joints.csv",))
        out = os.path.join(track, "figures")
        self.assert_succeeded(run_script(self.plot_py, track, "--truth", self.seq, "-o", out,
                                         "--dpi", 30))
        self.assert_plots(out, ("errors", "trajectories", "timing"), 30)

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
            with case(name):
                out = os.path.join(self.case_dir(), "out")
                self.assert_input_error(run_script(self.plot_py, *args, "-o", out), "plot",
                                        *fragments)
                assert not os.path.exists(out), "output folder made on bad input"

    def test_plot_bad_command_line(self):
        for args in ([], [self.track, "--dpi", "0"], [self.track, "--bogus"]):
            with case(args):
                assert run_script(self.plot_py, *args).returncode == 2

    def test_help(self):
        for script, options in ((self.plot_py, ("--truth", "-o", "--dpi")),
                                (self.report_py, ("--truth", "-o", "--frames", "--frames-dir"))):
            with case(script):
                result = run_script(script, "--help")
                self.assert_succeeded(result)
                for option in options:
                    assert option in result.stdout

    # ---- report.py ----------------------------------------------------------

    def test_report_with_truth(self):
        out = os.path.join(self.case_dir(), "report")
        dpi = 40
        result = run_script(self.report_py, self.track, "--truth", self.seq, "-o", out,
                            "--dpi", dpi)
        self.assert_succeeded(result)
        files = ["report.md"] + [n + ".png" for n in PLOT_NAMES] + ["strip.png", "report.png"]
        assert result.stdout.splitlines() == [os.path.join(out, f) for f in files]
        self.assert_plots(out, PLOT_NAMES, dpi)
        self.assert_figure(os.path.join(out, "strip.png"), pixels(report.STRIP_SIZE, dpi))
        self.assert_figure(os.path.join(out, "report.png"), pixels(report.SHEET_SIZE, dpi))

        md = read_text(os.path.join(out, "report.md"))
        for row in TABLE_ROWS:
            assert row in md
        assert (f"frames: {FRAMES - len(SKIPPED)} evaluated of {FRAMES} in the ground "
                f"truth, 0 missing, {len(SKIPPED)} skipped; {len(LOST)} lost") in md
        for step, value in expected_medians().items():
            assert f"| {step} | {value:.2f} |" in md
        assert f"{FRAMES} frames in stats.csv: {FRAMES - 3} ok, 2 lost, 1 skipped" in md
        assert "frame 20 lost: residual RMS 35.2 above 30" in md
        for f in files[1:]:
            assert f"]({f})" in md
        # 6 evenly spaced of the 29 frames with a joints.csv row and an image.
        assert "Frames 0, 6, 11, 18, 23, 29: the sequence's frames" in md
        # The sequence's frames, not an overlay: no magenta in the strip.
        assert not self.has_magenta(os.path.join(out, "strip.png"))

    def test_report_overlay_and_frames(self):
        track = self.track_copy(overlay=True)
        out = os.path.join(self.case_dir(), "r")
        result = run_script(self.report_py, track, "--truth", self.seq, "-o", out,
                            "--frames", "3,5,21",
                            "--dpi", 30)
        self.assert_succeeded(result)
        md = read_text(os.path.join(out, "report.md"))
        assert "Frames 3, 5, 21: the tracker's overlay images" in md
        strip = os.path.join(out, "strip.png")
        self.assert_figure(strip, pixels(report.STRIP_SIZE, 30))
        assert self.has_magenta(strip), "the overlay images are not in the strip"

    def test_report_without_truth(self):
        track = self.track_copy(without=("robot_joints.csv",))
        result = run_script(self.report_py, track, "--dpi", 30)
        self.assert_succeeded(result)
        out = os.path.join(track, "report")
        md = read_text(os.path.join(out, "report.md"))
        assert "No ground truth" in md
        assert "No frames to show" in md
        assert "(errors.png)" not in md
        assert "(strip.png)" not in md
        assert "(report.png)" in md
        self.assert_plots(out, ("trajectories", "timing"), 30)
        assert not os.path.exists(os.path.join(out, "strip.png"))
        self.assert_figure(os.path.join(out, "report.png"), pixels(report.SHEET_SIZE, 30))

        # The sequence's frames from --frames-dir instead.
        out = os.path.join(self.case_dir(), "r")
        result = run_script(self.report_py, track, "--frames-dir", os.path.join(self.seq, "frames"),
                            "-o", out, "--dpi", 30)
        self.assert_succeeded(result)
        self.assert_figure(os.path.join(out, "strip.png"), pixels(report.STRIP_SIZE, 30))
        assert "(strip.png)" in read_text(os.path.join(out, "report.md"))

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
            with case(name):
                out = os.path.join(self.case_dir(), "out")
                self.assert_input_error(run_script(self.report_py, *args, "-o", out), "report",
                                        *fragments)
                assert not os.path.exists(out), "output folder made on bad input"
        for frames in ("1,x", "1,1", ",".join(str(i) for i in range(13))):
            with case(frames=frames):
                assert run_script(self.report_py, self.track, "--frames", frames).returncode == 2

    # ---- helpers ------------------------------------------------------------

    def test_evenly_spaced(self):
        assert report.evenly_spaced(list(range(11))) == [0, 2, 4, 6, 8, 10]
        assert report.evenly_spaced([3, 9]) == [3, 9]
        assert report.evenly_spaced([]) == []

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

    @pytest.fixture
    def commands(self, request):
        """(mimic-synth, mimic-track), or the test skipped when ctest gave neither."""
        if not (request.config.getoption("--mimic-synth")
                and request.config.getoption("--mimic-track")):
            pytest.skip("needs --mimic-synth and --mimic-track")
        return request.getfixturevalue("mimic_synth"), request.getfixturevalue("mimic_track")

    def test_report_on_a_tracked_sequence(self, commands, data_dir, analysis_scripts, tmp_path):
        synth, track = commands
        seq, out = os.path.join(tmp_path, "seq"), os.path.join(tmp_path, "track")
        for command in ([synth, os.path.join(data_dir, "scenarios", "seed_arm.yaml"), "-o", seq,
                         "--frames", "8", "--quiet"],
                        [track, seq, "-o", out, "--overlay", os.path.join(out, "overlay") + "/",
                         "--quiet"]):
            result = run(*command)
            assert result.returncode == 0, f"{command}{output(result)}"
        result = run_script(os.path.join(analysis_scripts, "report.py"), out, "--truth", seq)
        self.assert_succeeded(result)
        folder = os.path.join(out, "report")
        dpi = plot.DEFAULT_DPI
        self.assert_plots(folder, ("errors", "trajectories", "timing"), dpi)
        self.assert_figure(os.path.join(folder, "strip.png"), pixels(report.STRIP_SIZE, dpi))
        self.assert_figure(os.path.join(folder, "report.png"), pixels(report.SHEET_SIZE, dpi))
        md = read_text(os.path.join(folder, "report.md"))
        for joint in ("shoulder", "elbow", "wrist"):
            assert re.search(rf"\| {joint} \| \d+\.\d{{3}} \|", md)
        assert "frames: 8 evaluated of 8 in the ground truth" in md
        assert "Frames 0, 1, 3, 4, 6, 7: the tracker's overlay images" in md
        assert "| per frame |" in md

