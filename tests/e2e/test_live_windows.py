"""mimic-track's windows, --init-click and --show, on a virtual display (Xvfb)
driven by xdotool: the fake camera (tests/fake_camera_track.cc) plays seed_arm
after holding its first frame still, as a person stands still while the
operator clicks.

Checks: joints clicked on the first frame start the model exactly there and
track as init.yaml with the same (whole) pixels does (also after a redo and
an undo); Esc cancels with nothing
written; --show draws every frame in a window and q in it ends the run with
complete outputs. Xvfb and xdotool come from debian-packages.txt.
"""

import os
import re
import subprocess
import time

import pytest

from harness import evaluate_means, output, read_text
from mimic_analysis import csv_files, yaml_files

TIMEOUT_S = 120
HOLD = 300  # frames the fake shows the first frame before it plays: 10 s to click
FRAMES = 90  # of the sequence it then plays
WINDOW = "mimic"


class HeldCamera:
    """The fake camera holding seed_arm's first frame, with mimic-track on it, on
    the virtual display."""

    def __init__(self, fake, seq, display, evaluate_py):
        self.fake, self.seq, self.display, self.evaluate_py = fake, seq, display, evaluate_py

    def init_pixels(self):
        """init.yaml's joints, in clicking order (the model's: shoulder, elbow, wrist)."""
        joints = yaml_files.load(os.path.join(self.seq, "init.yaml"))["joints"]
        pixels = {joint["name"]: (joint["u"], joint["v"]) for joint in joints}
        return [pixels[j] for j in ("shoulder", "elbow", "wrist")]

    def xdotool(self, *args):
        return subprocess.run(["xdotool", *map(str, args)], capture_output=True, text=True,
                              timeout=30, env={**os.environ, "DISPLAY": self.display})

    def shifted_truth(self, folder):
        """A copy of the ground truth as the held camera shows it once it plays:
        camera frame k >= HOLD is sequence frame k - HOLD. Not the held frames:
        a clicked run drops some of them while the operator clicks, and a mean
        over them would weigh the still and the moving frames differently from
        the file-started run's (0.46 mm at the wrist, measured, with the same
        pose at every frame both tracked)."""
        rows = read_text(os.path.join(self.seq, "ground_truth", "joints.csv")).splitlines()
        by_frame = {}
        for row in rows[1:]:
            frame, rest = row.split(",", 1)
            by_frame.setdefault(int(frame), []).append(rest)
        lines = [rows[0]]
        for k in range(HOLD, HOLD + FRAMES):
            lines += [f"{k},{rest}" for rest in by_frame[k - HOLD]]
        os.makedirs(os.path.join(folder, "ground_truth"))
        with open(os.path.join(folder, "ground_truth", "joints.csv"), "w",
                  encoding="utf-8") as out:
            out.write("\n".join(lines) + "\n")
        return folder

    def rounded_init(self, path):
        """init.yaml with its joint pixels rounded, as clicks give them."""
        text = re.sub(r"^(\s*[uv]: )(\S+)$", lambda m: f"{m.group(1)}{round(float(m.group(2)))}",
                      read_text(os.path.join(self.seq, "init.yaml")), flags=re.MULTILINE)
        with open(path, "w", encoding="utf-8") as out:
            out.write(text)
        return path

    def start(self, out, *track_options):
        """mimic-track on the held fake camera, on the virtual display."""
        seq = self.seq
        args = [self.fake, "--frames", seq, "--first", FRAMES, "--hold-first", HOLD,
                "--stop-after", HOLD + FRAMES, "--fps", 30, "--formats", "YUYV", "--",
                "/dev/video0", "-o", out, "--camera", os.path.join(seq, "camera.yaml"),
                "--model", os.path.join(seq, "model.yaml"), "--camera-timeout", 0.5, "--quiet",
                *track_options]
        return subprocess.Popen([str(a) for a in args], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "DISPLAY": self.display})

    def held_means(self, out, truth):
        """Per-joint mean errors (mm) of OUT against the held camera's ground truth,
        over the frames it plays (shifted_truth)."""
        moving = out + "_playing"
        os.makedirs(moving, exist_ok=True)
        for name in ("joints.csv", "stats.csv"):
            rows = read_text(os.path.join(out, name)).splitlines()
            kept = [rows[0]] + [row for row in rows[1:] if int(row.split(",", 1)[0]) >= HOLD]
            with open(os.path.join(moving, name), "w", encoding="utf-8") as stream:
                stream.write("\n".join(kept) + "\n")
        result, means = evaluate_means(self.evaluate_py, moving, truth, "--max-lost", 0,
                                       "--max-dropped", HOLD + FRAMES, timeout=TIMEOUT_S)
        if result.returncode != 0:
            raise AssertionError(f"evaluate.py failed{output(result)}")
        return means


@pytest.fixture(scope="module")
def camera(fake_camera_track, seed_arm_sequence, virtual_display, analysis_scripts):
    return HeldCamera(fake_camera_track, seed_arm_sequence, virtual_display,
                      os.path.join(analysis_scripts, "evaluate.py"))


@pytest.fixture(scope="module")
def reference(camera, tmp_path_factory):
    """(the held camera's ground truth, per-joint mean errors of a run started
    from a file): the same camera, started from a file with the pixels the
    clicks give. A click's whole pixel moves a joint by up to half a pixel, and
    depth (z = f L / d) by millimetres: clicks are compared with that, not with
    the exact init.yaml."""
    work = str(tmp_path_factory.mktemp("reference"))
    truth = camera.shifted_truth(os.path.join(work, "held_truth"))
    file_out = os.path.join(work, "file_run")
    init = camera.rounded_init(os.path.join(work, "rounded_init.yaml"))
    process = camera.start(file_out, "--init", init)
    _, stderr = process.communicate(timeout=TIMEOUT_S)
    if process.returncode != 3:
        raise AssertionError(f"the file-initialised run failed: {stderr}")
    return truth, camera.held_means(file_out, truth)


class LiveWindowsTest:
    @pytest.fixture(autouse=True)
    def given(self, camera, reference, tmp_path):
        """The held camera, the file-started reference, and this test's own folder."""
        self.camera = camera
        self.truth, self.file_means = reference
        self.tmp_path = str(tmp_path)
        self.started = []
        yield
        for process in self.started:  # a test that failed early leaves it running
            if process.poll() is None:
                process.kill()
                process.wait()

    def start(self, *track_options, init=True):
        out = os.path.join(self.tmp_path, "out")
        if init:
            track_options += ("--init", os.path.join(self.camera.seq, "init.yaml"))
        process = self.camera.start(out, *track_options)
        self.started.append(process)
        return process, out

    def window(self, process):
        """The id of mimic-track's window once it shows the frame (clicks before
        that would miss it)."""
        start = time.monotonic()
        while time.monotonic() - start < 30 and process.poll() is None:
            # This process's: an earlier test's window may not be gone yet.
            found = self.camera.xdotool("search", "--pid", process.pid, "--name", f"^{WINDOW}$")
            if found.returncode == 0 and found.stdout.strip():
                window = found.stdout.split()[0]
                if "Geometry: 640x480" in self.camera.xdotool("getwindowgeometry", window).stdout:
                    time.sleep(0.2)  # drawn, too
                    return window
            time.sleep(0.1)
        pytest.fail(f"no window named {WINDOW} appeared{self.finish(process, wait=False)}")

    @staticmethod
    def finish(process, wait=True):
        """Waits for the process (killing it after a while); its exit and output."""
        try:
            stdout, stderr = process.communicate(timeout=(HOLD + FRAMES) / 30 + 30 if wait else 5)
        except subprocess.TimeoutExpired:
            process.kill()
            stdout, stderr = process.communicate()
            stderr += "\n(killed: it did not end)"
        return f"\nexit {process.returncode}\nstdout:\n{stdout}\nstderr:\n{stderr}"

    def click(self, window, u, v):
        # Integer pixels: a click lands within half a pixel of the joint.
        assert self.camera.xdotool("mousemove", "--window", window, round(u), round(v),
                                   "click", "1").returncode == 0
        time.sleep(0.2)  # one waitKey round for the window to take it

    def key(self, window, name):
        assert self.camera.xdotool("key", "--window", window, name).returncode == 0
        time.sleep(0.2)

    def press_until(self, window, name, done):
        """Sends key NAME until done() holds (up to 10 times, a second apart): a
        key sent while the window redraws can be lost (Xvfb, no window manager),
        and these keys do no harm twice."""
        for _ in range(10):
            self.camera.xdotool("key", "--window", window, name)
            start = time.monotonic()
            while time.monotonic() - start < 1:
                if done():
                    return
                time.sleep(0.05)

    def confirm(self, window, out):
        """Enter, until tracking starts."""
        self.press_until(window, "Return", lambda: os.path.exists(os.path.join(out, "stats.csv")))

    def assert_tracks_like_the_file(self, process, out):
        details = self.finish(process)
        assert process.returncode == 3, details  # the fake went quiet at the end
        # The model starts where the clicks were.
        first = csv_files.read_joints(os.path.join(out, "joints.csv"))
        for (u, v), joint in zip(self.camera.init_pixels(), ("shoulder", "elbow", "wrist")):
            uv = (first.columns[joint]["u"][0], first.columns[joint]["v"][0])
            assert max(abs(uv[0] - round(u)), abs(uv[1] - round(v))) < 0.01, \
                f"{joint} at {uv}, clicked at {round(u)}, {round(v)}"
        stats = csv_files.read_stats(os.path.join(out, "stats.csv"))
        assert int(stats.frames[-1]) == HOLD + FRAMES - 1, details
        means = self.camera.held_means(out, self.truth)
        for joint, mean in self.file_means.items():
            assert abs(means[joint] - mean) < 0.3, \
                f"{joint}: {means[joint]:.3f} mm clicked, {mean:.3f} from the file"

    def test_clicked_joints_start_tracking(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        for u, v in self.camera.init_pixels():
            self.click(window, u, v)
        self.confirm(window, out)
        self.assert_tracks_like_the_file(process, out)

    def test_redo_and_undo(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        joints = self.camera.init_pixels()
        self.key(window, "Return")  # incomplete: refused
        self.click(window, 20, 20)
        self.click(window, 40, 40)
        self.key(window, "r")  # start over
        self.click(window, *joints[0])
        self.click(window, *joints[1])
        self.click(window, 600, 50)
        self.key(window, "u")  # take the wrong wrist back
        self.click(window, *joints[2])
        self.confirm(window, out)
        self.assert_tracks_like_the_file(process, out)

    def test_escape_cancels_with_nothing_written(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        self.click(window, *self.camera.init_pixels()[0])
        self.press_until(window, "Escape", lambda: process.poll() is not None)
        details = self.finish(process)
        assert process.returncode == 1, details
        assert "initialisation cancelled" in details
        assert not os.path.exists(os.path.join(out, "stats.csv")), details

    def test_show_draws_live_and_q_ends_the_run(self):
        process, out = self.start("--show")
        window = self.window(process)
        stats = os.path.join(out, "stats.csv")
        start = time.monotonic()
        while time.monotonic() - start < 30 and process.poll() is None:
            if os.path.exists(stats) and read_text(stats).count("\n") > 20:
                break
            time.sleep(0.05)
        geometry = self.camera.xdotool("getwindowgeometry", window).stdout
        assert "640x480" in geometry, self.finish(process, wait=False)  # the frame, at its size
        self.press_until(window, "q", lambda: process.poll() is not None)
        details = self.finish(process)
        assert process.returncode == 0, details
        table = csv_files.read_stats(stats)
        assert len(table) > 20
        assert int(table.frames[-1]) < HOLD + FRAMES - 1, "q did not end the run"
        assert read_text(os.path.join(out, "joints.csv")).endswith("\n")
