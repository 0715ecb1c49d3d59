#!/usr/bin/python3
"""Command-line tests of mimic-calibrate: OpenCV's chessboard photographs, refusals, bad
command lines, interruption, a video, and live views through a fake camera.

  test_calibrate_cli.py --calibrate build/bin/mimic-calibrate
      --fake build/bin/fake_camera_calibrate --images /usr/share/doc/opencv-doc/examples/data
      --data data --tmp build/python/tmp/calibrate_cli [unittest options, e.g. -v or a test name]

The photographs are OpenCV's left01.jpg .. left14.jpg (13 views of a 9x6 board of 25 mm
squares; there is no left10), from Debian's opencv-doc, copied into a fresh folder under --tmp
(removed when every test passed, kept for inspection otherwise). Camera files are read back with
OpenCV's own cv2.FileStorage (python3-opencv). The fake camera (tests/fake_camera_calibrate.cc,
mimic-calibrate's own code with the fake behind the V4L2 seam) plays the photographs, each held
for a third of a second, on the real clock; the --show window is tested on a virtual display
(Xvfb, keys sent with xdotool).
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import unittest

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output  # noqa: E402

CALIBRATE = FAKE = IMAGES = DATA = WORK = None  # set by main()
TIMEOUT_S = 120  # one calibration of the 13 photographs takes under a second
LEFT = [f"left{i:02d}.jpg" for i in range(1, 15) if i != 10]
BOARD = ["--board", "9x6", "--square", "0.025"]
ERROR_PREFIX = "mimic-calibrate: error: "
DEVICE = "/dev/video0"  # the fake's path
EXIT_INTERRUPTED = 130


def run(*args, env=None, timeout=TIMEOUT_S):
    return subprocess.run([CALIBRATE, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def run_fake(fake_options, *args):
    return subprocess.run([FAKE, *map(str, fake_options), "--", *map(str, args)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)


def copy_images(folder, names):
    os.makedirs(folder, exist_ok=True)
    for name in names:
        shutil.copy(os.path.join(IMAGES, name), os.path.join(folder, name))
    return folder


def printed(stdout):
    """(RMS, [(view, error)], (fx, fy, cx, cy)) from mimic-calibrate's summary."""
    lines = stdout.splitlines()
    rms = None
    for line in lines:
        match = re.match(r"RMS reprojection error: ([0-9.]+) px$", line)
        if match:
            rms = float(match.group(1))
    start = lines.index("per-view errors (px):")
    views = []
    for line in lines[start + 1:]:
        match = re.match(r"  (\S.*?) +([0-9.]+)$", line)  # names may hold spaces ("frame 12")
        if not match:
            break
        views.append((match.group(1), float(match.group(2))))
    intrinsics = None
    for line in lines:
        match = re.match(r"fx ([0-9.]+)  fy ([0-9.]+)  cx ([0-9.]+)  cy ([0-9.]+) \(px\)$", line)
        if match:
            intrinsics = tuple(float(v) for v in match.groups())
    return rms, views, intrinsics


def read_camera(path):
    """The camera file as OpenCV's tools read it: a dict of its fields."""
    storage = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    if not storage.isOpened():
        raise AssertionError(f"{path}: cv2.FileStorage cannot open it")
    node = storage.getNode
    camera = {
        "image_width": int(node("image_width").real()),
        "image_height": int(node("image_height").real()),
        "camera_matrix": node("camera_matrix").mat(),
        "distortion_coefficients": node("distortion_coefficients").mat(),
    }
    for name in ("nframes", "board_width", "board_height", "square_size",
                 "avg_reprojection_error"):
        if not node(name).empty():
            camera[name] = node(name).real()
    if not node("per_view_reprojection_errors").empty():
        camera["per_view_reprojection_errors"] = node("per_view_reprojection_errors").mat()
    views = node("views")
    if not views.empty():
        camera["views"] = [views.at(i).string() for i in range(views.size())]
    storage.release()
    return camera


class CalibrateCliTest(cli_testing.CaseFiles, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.left = copy_images(os.path.join(WORK, "left"), LEFT)
        cls.out = os.path.join(WORK, "left_camera.yaml")
        cls.left_run = run(cls.left, "-o", cls.out, *BOARD)
        shipped = read_camera(os.path.join(DATA, "cameras", "opencv_left_intrinsics.yml"))
        cls.shipped_fx = shipped["camera_matrix"][0, 0]

    def assertOneLineError(self, result, *fragments, code=1):
        """Exit CODE and a single stderr line, the error, naming FRAGMENTS."""
        self.assertEqual(result.returncode, code, output(result))
        self.assertTrue(result.stderr.startswith(ERROR_PREFIX), result.stderr)
        self.assertEqual(result.stderr.count("\n"), 1, f"not one line:\n{result.stderr}")
        for fragment in fragments:
            self.assertIn(fragment, result.stderr)

    def assertUsageError(self, result, *fragments):
        self.assertEqual(result.returncode, 2, output(result))
        self.assertIn("usage: mimic-calibrate", result.stderr)
        self.assertEqual(result.stdout, "")
        for fragment in fragments:
            self.assertIn(fragment, result.stderr)

    def assertNothingWritten(self, path):
        self.assertFalse(os.path.exists(path), f"{path} was written")
        self.assertFalse(os.path.exists(path + ".tmp"), f"{path}.tmp left behind")

    # ---- the photographs ----------------------------------------------------

    def test_photographs_are_calibrated_and_written(self):
        result = self.left_run
        self.assertEqual(result.returncode, 0, output(result))
        self.assertEqual(result.stderr, "")
        for name in LEFT:
            self.assertIn(f"{name}: board found\n", result.stdout)
        rms, views, (fx, fy, cx, cy) = printed(result.stdout)
        self.assertLess(rms, 0.5)
        self.assertEqual([name for name, _ in views], LEFT)
        self.assertTrue(all(0 < error < 1.5 for _, error in views), views)
        self.assertIn(f"wrote {self.out}\n", result.stdout)
        self.assertAlmostEqual(fx, self.shipped_fx, delta=0.01 * self.shipped_fx)
        self.assertAlmostEqual(fy, self.shipped_fx, delta=0.01 * self.shipped_fx)
        self.assertAlmostEqual(cx, 320, delta=40)
        self.assertAlmostEqual(cy, 240, delta=30)

        camera = read_camera(self.out)
        self.assertEqual((camera["image_width"], camera["image_height"]), (640, 480))
        k = camera["camera_matrix"]
        self.assertEqual(k.shape, (3, 3))
        np.testing.assert_allclose(k, [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], atol=6e-4)
        self.assertEqual(camera["distortion_coefficients"].size, 5)
        self.assertEqual(camera["nframes"], 13)
        self.assertEqual((camera["board_width"], camera["board_height"]), (9, 6))
        self.assertAlmostEqual(camera["square_size"], 0.025)
        self.assertAlmostEqual(camera["avg_reprojection_error"], rms, places=4)
        np.testing.assert_allclose(camera["per_view_reprojection_errors"].ravel(),
                                   [error for _, error in views], atol=6e-5)
        self.assertEqual(camera["views"], LEFT)
        self.assertNotIn("left_camera.yaml.tmp", os.listdir(WORK))

    def test_quiet_prints_nothing(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(self.left, "-o", out, *BOARD, "--quiet")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertEqual((result.stdout, result.stderr), ("", ""))
        self.assertEqual(read_camera(out)["nframes"], 13)

    def test_images_without_the_board_are_said_and_left_out(self):
        folder = copy_images(os.path.join(self.case_dir(), "images"), LEFT[:6])
        blank = np.full((480, 640), 128, np.uint8)
        self.assertTrue(cv2.imwrite(os.path.join(folder, "left03b.png"), blank))
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(folder, "-o", out, *BOARD)
        self.assertEqual(result.returncode, 0, output(result))
        self.assertIn("left03b.png: no board\n", result.stdout)
        self.assertEqual([name for name, _ in printed(result.stdout)[1]], LEFT[:6])
        self.assertEqual(read_camera(out)["views"], LEFT[:6])

    # ---- refusals: exit 1, one line, nothing written -----------------------------

    def test_two_board_images_are_too_few(self):
        folder = copy_images(os.path.join(self.case_dir(), "two"), LEFT[:2])
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(folder, "-o", out, *BOARD)
        self.assertOneLineError(result, folder, "only 2 views of the 9x6 board", "at least 5",
                                "--min-views", "nothing written")
        self.assertIn("left02.jpg: board found", result.stdout)
        self.assertNothingWritten(out)
        # --min-views lowers the bar, to 3 at the least.
        result = run(folder, "-o", out, *BOARD, "--min-views", 3)
        self.assertOneLineError(result, "only 2 views", "at least 3")
        self.assertNothingWritten(out)

    def test_an_error_above_the_limit_is_refused(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(self.left, "-o", out, *BOARD, "--max-rms", "0.1")
        self.assertOneLineError(result, "RMS reprojection error", "above the limit of 0.100 px",
                                "--max-rms", "the worst view is left", "nothing written")
        # The figures are printed all the same, to find the bad view by.
        rms, views, _ = printed(result.stdout)
        self.assertGreater(rms, 0.1)
        self.assertEqual(len(views), 13)
        self.assertNotIn("wrote", result.stdout)
        self.assertNothingWritten(out)

    def test_an_image_of_another_size_is_named(self):
        folder = copy_images(os.path.join(self.case_dir(), "sizes"), LEFT[:5])
        small = cv2.resize(cv2.imread(os.path.join(IMAGES, LEFT[5])), (480, 360),
                           interpolation=cv2.INTER_AREA)
        self.assertTrue(cv2.imwrite(os.path.join(folder, "left06_small.png"), small))
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(folder, "-o", out, *BOARD)
        self.assertIn("left06_small.png: board found", result.stdout)
        self.assertOneLineError(result, "left06_small.png: 480x360", "left01.jpg is 640x480")
        self.assertNothingWritten(out)

    def test_a_missing_source_is_named(self):
        missing = os.path.join(self.case_dir(), "no_such_folder")
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(missing, "-o", out, *BOARD)
        self.assertOneLineError(result, f"{missing}: no such file or folder")
        self.assertEqual(result.stdout, "")
        self.assertNothingWritten(out)
        empty = os.path.join(self.case_dir(), "empty")
        os.makedirs(empty)
        self.assertOneLineError(run(empty, "-o", out, *BOARD), f"{empty}: holds no images")

    def test_an_output_that_cannot_be_written_is_refused_first(self):
        out = os.path.join(self.case_dir(), "no_such_folder", "camera.yaml")
        result = run(self.left, "-o", out, *BOARD)
        self.assertOneLineError(result, out, "no such folder")
        self.assertEqual(result.stdout, "", "the images were read first")
        result = run(self.left, "-o", self.case_dir(), *BOARD)
        self.assertOneLineError(result, "is a folder")

    def test_show_without_a_display(self):
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run(self.left, "-o", out, *BOARD, "--show", env=env)
        self.assertOneLineError(result, "--show needs a window", "no display is available")
        self.assertEqual(result.stdout, "")
        self.assertNothingWritten(out)

    # ---- the command line ---------------------------------------------------------

    def test_help_and_version(self):
        result = run("--help")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertTrue(result.stdout.startswith("usage: mimic-calibrate SOURCE -o FILE --board"),
                        result.stdout)
        for option in ("--board", "--square", "--min-views", "--max-rms", "--show", "--views",
                       "--fps", "--size", "--camera-timeout", "--quiet", "Exit status"):
            self.assertIn(option, result.stdout)
        result = run("--version")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertRegex(result.stdout, r"^mimic \d+\.\d+\.\d+ \(data: .+\)\n$")

    def test_bad_command_lines_exit_2(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        good = [self.left, "-o", out, *BOARD]
        cases = {
            "--board 9x6junk": ([self.left, "-o", out, "--board", "9x6junk", "--square", "0.025"],
                                "9x6junk"),
            "--board 1x6": ([self.left, "-o", out, "--board", "1x6", "--square", "0.025"], "1x6"),
            "--board 9": ([self.left, "-o", out, "--board", "9", "--square", "0.025"], "--board"),
            "--square 0": ([self.left, "-o", out, "--board", "9x6", "--square", "0"], "--square"),
            "--square -1": ([self.left, "-o", out, "--board", "9x6", "--square", "-1"],
                            "--square"),
            "--square nan": ([self.left, "-o", out, "--board", "9x6", "--square", "nan"],
                             "--square"),
            "--square 2cm": ([self.left, "-o", out, "--board", "9x6", "--square", "2cm"],
                             "--square"),
            "no -o": ([self.left, *BOARD], "--output"),
            "no --board": ([self.left, "-o", out, "--square", "0.025"], "--board"),
            "no --square": ([self.left, "-o", out, "--board", "9x6"], "--square"),
            "no SOURCE": (["-o", out, *BOARD], "SOURCE"),
            "two SOURCEs": ([self.left, self.left, "-o", out, *BOARD], ""),
            "--min-views 2": (good + ["--min-views", "2"], "--min-views"),
            "--min-views 5x": (good + ["--min-views", "5x"], "--min-views"),
            "--max-rms 0": (good + ["--max-rms", "0"], "--max-rms"),
            "unknown option": (good + ["--frobnicate"], "--frobnicate"),
            "--fps on images": (good + ["--fps", "15"], "are for cameras"),
            "--views on images": (good + ["--views", "8"], "--views is for cameras and videos"),
        }
        for name, (args, fragment) in cases.items():
            with self.subTest(name):
                result = run(*args)
                self.assertUsageError(result, fragment)
                self.assertNothingWritten(out)

    # ---- interruption -------------------------------------------------------------

    def test_interrupted_on_files_writes_nothing(self):
        # 12 copies of the photographs: seconds of work, interrupted after the first image.
        folder = os.path.join(self.case_dir(), "many")
        os.makedirs(folder)
        for copy in range(12):
            for name in LEFT:
                shutil.copy(os.path.join(self.left, name),
                            os.path.join(folder, f"{copy:02d}_{name}"))
        out = os.path.join(self.case_dir(), "camera.yaml")
        for sig in (signal.SIGINT, signal.SIGTERM):
            with self.subTest(signal=sig.name):
                process = subprocess.Popen([CALIBRATE, folder, "-o", out, *BOARD],
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                           text=True)
                first = process.stdout.readline()
                self.assertIn("board found", first)
                self.assertIsNone(process.poll(), "mimic-calibrate ended before it could be "
                                                  "interrupted")
                process.send_signal(sig)
                stdout, stderr = process.communicate(timeout=TIMEOUT_S)
                self.assertEqual(process.returncode, EXIT_INTERRUPTED, stderr)
                self.assertIn("mimic-calibrate: interrupted; nothing written", stderr)
                self.assertNotIn("wrote", stdout)
                self.assertNothingWritten(out)

    # ---- a video: its views are chosen -------------------------------------------

    def test_video_views_are_the_board_held_still_somewhere_new(self):
        video = os.path.join(self.case_dir(), "boards.avi")
        writer = cv2.VideoWriter(video, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
        self.assertTrue(writer.isOpened())
        for name in LEFT:
            image = cv2.imread(os.path.join(self.left, name))
            for _ in range(4):  # held for 4 frames
                writer.write(image)
        writer.release()
        out = os.path.join(self.case_dir(), "camera.yaml")
        # Of the 13, 9 are far enough apart from one another (left09 is near left01, left12
        # to left14 near one another): 8 asked for.
        result = run(video, "-o", out, *BOARD, "--views", 8)
        self.assertEqual(result.returncode, 0, output(result))
        taken = re.findall(r"^view (\d+) of 8: frame (\d+)$", result.stdout, re.MULTILINE)
        self.assertEqual([int(n) for n, _ in taken], list(range(1, 9)))
        # Each photograph at most once: frames 4k .. 4k+3 show photograph k.
        photos = [int(frame) // 4 for _, frame in taken]
        self.assertEqual(len(set(photos)), 8, photos)
        camera = read_camera(out)
        self.assertEqual(camera["nframes"], 8)
        self.assertLess(camera["avg_reprojection_error"], 0.5)
        self.assertAlmostEqual(camera["camera_matrix"][0, 0], self.shipped_fx,
                               delta=0.02 * self.shipped_fx)

    # ---- live, through the fake camera -------------------------------------------

    def fake_options(self, *extra):
        return ["--frames", self.left, "--hold", "10", "--fps", "30", *extra]

    def test_fake_camera_views_are_taken_by_themselves(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD, "--views", 8,
                          "--camera-timeout", "0.5")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertIn(f"mimic-calibrate: camera {DEVICE} (Fake Camera, 640x480 GREY", result.stderr)
        taken = re.findall(r"^view (\d+) of 8: frame (\d+)$", result.stdout, re.MULTILINE)
        self.assertEqual([int(n) for n, _ in taken], list(range(1, 9)), result.stdout)
        # Every view a different photograph: the fake shows photograph k in frames 10k .. 10k+9.
        photos = [int(frame) // 10 % len(LEFT) for _, frame in taken]
        self.assertEqual(len(set(photos)), 8, photos)
        rms, views, _ = printed(result.stdout)
        self.assertLess(rms, 0.5)
        self.assertEqual([name for name, _ in views], [f"frame {frame}" for _, frame in taken])
        camera = read_camera(out)
        self.assertEqual(camera["nframes"], 8)
        self.assertAlmostEqual(camera["camera_matrix"][0, 0], self.shipped_fx,
                               delta=0.02 * self.shipped_fx)

    def test_fake_camera_going_quiet_calibrates_the_views_taken(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        # 8 photographs, then nothing: fewer than the 15 views asked for.
        result = run_fake(self.fake_options("--stop-after", 80), DEVICE, "-o", out, *BOARD,
                          "--camera-timeout", "0.5")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertRegex(result.stderr, rf"{DEVICE}: no frame for 500 ms \(camera stopped "
                                        r"delivering\); calibrating the [5-8] views taken")
        self.assertIn(read_camera(out)["nframes"], range(5, 9))

    def test_fake_camera_going_quiet_with_too_few_views_writes_nothing(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run_fake(self.fake_options("--stop-after", 25), DEVICE, "-o", out, *BOARD,
                          "--camera-timeout", "0.5", "--quiet")
        self.assertEqual(result.returncode, 1, output(result))
        errors = [line for line in result.stderr.splitlines() if line.startswith(ERROR_PREFIX)]
        self.assertEqual(len(errors), 1, result.stderr)
        self.assertRegex(errors[0], r"only [0-3] views? of the 9x6 board, at least 5 needed")
        self.assertNothingWritten(out)

    def test_fake_camera_interrupted_calibrates_the_views_taken(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        process = subprocess.Popen([FAKE, *self.fake_options(), "--", DEVICE, "-o", out, *BOARD],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lines = []
        while not lines or not lines[-1].startswith("view 6 of 15"):
            line = process.stdout.readline()
            self.assertTrue(line, "the fake run ended before 6 views")
            lines.append(line)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=TIMEOUT_S)
        self.assertEqual(process.returncode, 0, f"{stdout}\n{stderr}")
        self.assertIn(f"wrote {out}", stdout)
        self.assertIn(read_camera(out)["nframes"], (6, 7))

    def test_fake_camera_preview_window_space_takes_a_view_and_q_finishes(self):
        xvfb, display = cli_testing.start_xvfb()
        process = None
        try:
            env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
            env["DISPLAY"] = display
            out = os.path.join(self.case_dir(), "camera.yaml")
            process = subprocess.Popen([FAKE, *self.fake_options(), "--", DEVICE, "-o", out,
                                        *BOARD, "--show"], stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True, env=env)
            lines = []
            reader = threading.Thread(target=lambda: lines.extend(iter(process.stdout.readline,
                                                                       "")))
            reader.start()
            found = subprocess.run(["xdotool", "search", "--sync", "--name", "mimic-calibrate"],
                                   capture_output=True, text=True, timeout=30, env=env)
            window = found.stdout.split()[0]

            def press_until(key, done):
                # A key sent while the window redraws can be lost (Xvfb, no window manager).
                for _ in range(10):
                    subprocess.run(["xdotool", "key", "--window", window, key], env=env,
                                   capture_output=True, timeout=30)
                    start = time.monotonic()
                    while time.monotonic() - start < 1:
                        if done():
                            return
                        time.sleep(0.05)

            press_until("space", lambda: any("(space)" in line for line in lines))
            start = time.monotonic()  # enough views to calibrate, then q
            while sum(line.startswith("view ") for line in lines) < 6:
                self.assertLess(time.monotonic() - start, 30, "no 6 views in 30 s")
                time.sleep(0.05)
            press_until("q", lambda: process.poll() is not None)
            process.wait(timeout=TIMEOUT_S)
            reader.join()
            stderr = process.stderr.read()
        finally:
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
            xvfb.terminate()
            xvfb.wait()
        stdout = "".join(lines)
        self.assertEqual(process.returncode, 0, f"{stdout}\n{stderr}")
        taken = re.findall(r"^view (\d+) of 15: frame \d+( \(space\))?$", stdout, re.MULTILINE)
        self.assertTrue(any(space for _, space in taken), stdout)
        self.assertLess(len(taken), 15, "q did not end the capture")
        self.assertEqual(read_camera(out)["nframes"], len(taken))

    def test_fake_camera_faults_and_options(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = run_fake(self.fake_options(), "/dev/video1", "-o", out, *BOARD)
        self.assertOneLineError(result, "/dev/video1: no such device")
        self.assertNothingWritten(out)
        result = run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD, "--views", 4)
        self.assertUsageError(result, "--views 4 is below --min-views 5")
        result = run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD, "--size", "640x480junk")
        self.assertUsageError(result, "--size")


def main():
    global CALIBRATE, FAKE, IMAGES, DATA, WORK
    parser = argparse.ArgumentParser(description="Command-line tests of mimic-calibrate.",
                                     epilog="Further arguments go to unittest "
                                            "(e.g. -v, a test name).")
    parser.add_argument("--calibrate", required=True, metavar="PATH",
                        help="the mimic-calibrate binary")
    parser.add_argument("--fake", required=True, metavar="PATH",
                        help="the fake_camera_calibrate binary")
    parser.add_argument("--images", required=True, metavar="DIR",
                        help="opencv-doc's examples/data folder (left01.jpg ...)")
    parser.add_argument("--data", required=True, metavar="DIR", help="the project's data/ folder")
    parser.add_argument("--tmp", required=True, metavar="DIR", help="where to write test files")
    args, rest = parser.parse_known_args()
    CALIBRATE = os.path.abspath(args.calibrate)
    FAKE = os.path.abspath(args.fake)
    IMAGES = os.path.abspath(args.images)
    DATA = os.path.abspath(args.data)
    for option, path in (("--calibrate", CALIBRATE), ("--fake", FAKE)):
        if not os.access(path, os.X_OK):
            parser.error(f"{option} {path}: not an executable")
    missing = [name for name in LEFT if not os.path.isfile(os.path.join(IMAGES, name))]
    if missing:
        parser.error(f"--images {args.images}: no {', '.join(missing)} (Debian's opencv-doc)")
    WORK = cli_testing.make_work_dir(args.tmp)
    return cli_testing.run_unittests(WORK, rest)


if __name__ == "__main__":
    sys.exit(main())
