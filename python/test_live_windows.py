#!/usr/bin/python3
"""mimic-track's windows, --init-click and --show, on a virtual display (Xvfb)
driven by xdotool: the fake camera (tests/fake_camera_track.cc) plays seed_arm
after holding its first frame still, as a person stands still while the
operator clicks.

  test_live_windows.py --fake build/bin/fake_camera_track --sequence build/sequences/seed_arm
      --evaluate python/evaluate.py --tmp build/python/tmp/live_windows [unittest options]

Checks: joints clicked on the first frame start the model exactly there and
track as init.yaml with the same (whole) pixels does (also after a redo and
an undo); Esc cancels with nothing
written; --show draws every frame in a window and q in it ends the run with
complete outputs. Xvfb and xdotool come from debian-packages.txt.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output, read_text  # noqa: E402
import mimic_csv  # noqa: E402

FAKE = SEQ = EVALUATE = WORK = None  # set by main()
DISPLAY = None  # ":N" of the Xvfb this run started
TIMEOUT_S = 120
HOLD = 300  # frames the fake shows the first frame before it plays: 10 s to click
FRAMES = 90  # of the sequence it then plays
WINDOW = "mimic"


def init_pixels():
    """init.yaml's joints, in clicking order (the model's: shoulder, elbow, wrist)."""
    text = read_text(os.path.join(SEQ, "init.yaml"))
    pixels, name = {}, None
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("name:"):
            name = line.split(":", 1)[1].strip()
        elif line.startswith("u:"):
            u = float(line.split(":", 1)[1])
        elif line.startswith("v:") and name is not None:
            pixels[name] = (u, float(line.split(":", 1)[1]))
            name = None
    return [pixels[j] for j in ("shoulder", "elbow", "wrist")]


def xdotool(*args):
    return subprocess.run(["xdotool", *map(str, args)], capture_output=True, text=True,
                          timeout=30, env={**os.environ, "DISPLAY": DISPLAY})


def shifted_truth(folder):
    """A copy of the ground truth as the held camera shows it: camera frame k
    is sequence frame max(k - HOLD, 0)."""
    rows = read_text(os.path.join(SEQ, "ground_truth", "joints.csv")).splitlines()
    by_frame = {}
    for row in rows[1:]:
        frame, rest = row.split(",", 1)
        by_frame.setdefault(int(frame), []).append(rest)
    lines = [rows[0]]
    for k in range(HOLD + FRAMES):
        lines += [f"{k},{rest}" for rest in by_frame[max(k - HOLD, 0)]]
    os.makedirs(os.path.join(folder, "ground_truth"))
    with open(os.path.join(folder, "ground_truth", "joints.csv"), "w", encoding="utf-8") as out:
        out.write("\n".join(lines) + "\n")
    return folder


def rounded_init(path):
    """init.yaml with its joint pixels rounded, as clicks give them."""
    text = re.sub(r"^(\s*[uv]: )(\S+)$", lambda m: f"{m.group(1)}{round(float(m.group(2)))}",
                  read_text(os.path.join(SEQ, "init.yaml")), flags=re.MULTILINE)
    with open(path, "w", encoding="utf-8") as out:
        out.write(text)
    return path


def start_fake(out, *track_options):
    """mimic-track on the held fake camera, on the virtual display."""
    args = [FAKE, "--frames", SEQ, "--first", FRAMES, "--hold-first", HOLD,
            "--stop-after", HOLD + FRAMES, "--fps", 30, "--formats", "YUYV", "--",
            "/dev/video0", "-o", out, "--camera", os.path.join(SEQ, "camera.yaml"),
            "--model", os.path.join(SEQ, "model.yaml"), "--camera-timeout", 0.5, "--quiet",
            *track_options]
    return subprocess.Popen([str(a) for a in args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "DISPLAY": DISPLAY})


def held_means(out, truth):
    """Per-joint mean errors (mm) of OUT against the held camera's ground truth."""
    result, means = cli_testing.evaluate_means(
        EVALUATE, out, truth, "--max-lost", 0, "--max-dropped", HOLD + FRAMES, timeout=TIMEOUT_S)
    if result.returncode != 0:
        raise AssertionError(f"evaluate.py failed{output(result)}")
    return means


class LiveWindowsTest(cli_testing.CaseFiles, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.truth = shifted_truth(os.path.join(WORK, "held_truth"))
        # The reference: the same camera, started from a file with the pixels
        # the clicks give. A click's whole pixel moves a joint by up to half a
        # pixel, and depth (z = f L / d) by millimetres: clicks are compared
        # with that, not with the exact init.yaml.
        file_out = os.path.join(WORK, "file_run")
        init = rounded_init(os.path.join(WORK, "rounded_init.yaml"))
        process = start_fake(file_out, "--init", init)
        _, stderr = process.communicate(timeout=TIMEOUT_S)
        if process.returncode != 3:
            raise AssertionError(f"the file-initialised run failed: {stderr}")
        cls.file_means = held_means(file_out, cls.truth)

    def start(self, *track_options, init=True):
        out = os.path.join(self.case_dir(), "out")
        if init:
            track_options += ("--init", os.path.join(SEQ, "init.yaml"))
        process = start_fake(out, *track_options)
        self.addCleanup(lambda: process.poll() is None and (process.kill(), process.wait()))
        return process, out

    def window(self, process):
        """The id of mimic-track's window once it shows the frame (clicks before
        that would miss it)."""
        start = time.monotonic()
        while time.monotonic() - start < 30 and process.poll() is None:
            # This process's: an earlier test's window may not be gone yet.
            found = xdotool("search", "--pid", process.pid, "--name", f"^{WINDOW}$")
            if found.returncode == 0 and found.stdout.strip():
                window = found.stdout.split()[0]
                if "Geometry: 640x480" in xdotool("getwindowgeometry", window).stdout:
                    time.sleep(0.2)  # drawn, too
                    return window
            time.sleep(0.1)
        self.fail(f"no window named {WINDOW} appeared{self.finish(process, wait=False)}")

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
        self.assertEqual(xdotool("mousemove", "--window", window, round(u), round(v),
                                 "click", "1").returncode, 0)
        time.sleep(0.2)  # one waitKey round for the window to take it

    def key(self, window, name):
        self.assertEqual(xdotool("key", "--window", window, name).returncode, 0)
        time.sleep(0.2)

    @staticmethod
    def press_until(window, name, done):
        """Sends key NAME until done() holds (up to 10 times, a second apart): a
        key sent while the window redraws can be lost (Xvfb, no window manager),
        and these keys do no harm twice."""
        for _ in range(10):
            xdotool("key", "--window", window, name)
            start = time.monotonic()
            while time.monotonic() - start < 1:
                if done():
                    return
                time.sleep(0.05)

    def confirm(self, window, out):
        """Enter, until tracking starts."""
        self.press_until(window, "Return", lambda: os.path.exists(os.path.join(out, "stats.csv")))

    def assertTracksLikeTheFile(self, process, out):
        details = self.finish(process)
        self.assertEqual(process.returncode, 3, details)  # the fake went quiet at the end
        # The model starts where the clicks were.
        first = mimic_csv.read_joints(os.path.join(out, "joints.csv"))
        for (u, v), joint in zip(init_pixels(), ("shoulder", "elbow", "wrist")):
            uv = (first.columns[joint]["u"][0], first.columns[joint]["v"][0])
            self.assertLess(max(abs(uv[0] - round(u)), abs(uv[1] - round(v))), 0.01,
                            f"{joint} at {uv}, clicked at {round(u)}, {round(v)}")
        stats = mimic_csv.read_stats(os.path.join(out, "stats.csv"))
        self.assertEqual(int(stats.frames[-1]), HOLD + FRAMES - 1, details)
        means = held_means(out, self.truth)
        for joint, mean in self.file_means.items():
            self.assertLess(abs(means[joint] - mean), 0.3,
                            f"{joint}: {means[joint]:.3f} mm clicked, {mean:.3f} from the file")

    def test_clicked_joints_start_tracking(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        for u, v in init_pixels():
            self.click(window, u, v)
        self.confirm(window, out)
        self.assertTracksLikeTheFile(process, out)

    def test_redo_and_undo(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        joints = init_pixels()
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
        self.assertTracksLikeTheFile(process, out)

    def test_escape_cancels_with_nothing_written(self):
        process, out = self.start("--init-click", init=False)
        window = self.window(process)
        self.click(window, *init_pixels()[0])
        self.press_until(window, "Escape", lambda: process.poll() is not None)
        details = self.finish(process)
        self.assertEqual(process.returncode, 1, details)
        self.assertIn("initialisation cancelled", details)
        self.assertFalse(os.path.exists(os.path.join(out, "stats.csv")), details)

    def test_show_draws_live_and_q_ends_the_run(self):
        process, out = self.start("--show")
        window = self.window(process)
        stats = os.path.join(out, "stats.csv")
        start = time.monotonic()
        while time.monotonic() - start < 30 and process.poll() is None:
            if os.path.exists(stats) and read_text(stats).count("\n") > 20:
                break
            time.sleep(0.05)
        geometry = xdotool("getwindowgeometry", window).stdout
        self.assertIn("640x480", geometry)  # the frame, at its size, nothing around it
        self.press_until(window, "q", lambda: process.poll() is not None)
        details = self.finish(process)
        self.assertEqual(process.returncode, 0, details)
        table = mimic_csv.read_stats(stats)
        self.assertGreater(len(table), 20)
        self.assertLess(int(table.frames[-1]), HOLD + FRAMES - 1, "q did not end the run")
        self.assertTrue(read_text(os.path.join(out, "joints.csv")).endswith("\n"))


def main():
    global FAKE, SEQ, EVALUATE, WORK, DISPLAY
    parser = argparse.ArgumentParser(description="mimic-track's windows on a virtual display.",
                                     epilog="Further arguments go to unittest.")
    parser.add_argument("--fake", required=True, help="the fake_camera_track binary")
    parser.add_argument("--sequence", required=True, help="the generated seed_arm sequence")
    parser.add_argument("--evaluate", required=True, help="python/evaluate.py")
    parser.add_argument("--tmp", required=True, help="where to write test files")
    args, rest = parser.parse_known_args()
    FAKE, SEQ = os.path.abspath(args.fake), os.path.abspath(args.sequence)
    EVALUATE = os.path.abspath(args.evaluate)
    for tool in ("Xvfb", "xdotool"):
        if shutil.which(tool) is None:
            parser.error(f"{tool} is not installed (debian-packages.txt lists it)")
    WORK = cli_testing.make_work_dir(args.tmp)
    xvfb, DISPLAY = cli_testing.start_xvfb()
    try:
        return cli_testing.run_unittests(WORK, rest)
    finally:
        xvfb.terminate()
        xvfb.wait()


if __name__ == "__main__":
    sys.exit(main())
