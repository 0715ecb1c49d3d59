"""Command-line tests of mimic-calibrate: OpenCV's chessboard photographs, refusals, bad
command lines, interruption, a video, and live views through a fake camera.

The photographs are OpenCV's left01.jpg .. left14.jpg (13 views of a 9x6 board of 25 mm
squares; there is no left10), from Debian's opencv-doc (--opencv-images), copied into
pytest's temporary folder once for the module. Camera files are read back with
OpenCV's own cv2.FileStorage (python3-opencv). The fake camera (tests/fake_camera_calibrate.cc,
mimic-calibrate's own code with the fake behind the V4L2 seam) plays the photographs, each held
for a third of a second, on the real clock; the --show window is tested on a virtual display
(Xvfb, keys sent with xdotool).
"""

import os
import re
import shutil
import signal
import subprocess
import threading
import time

import cv2
import numpy as np
import pytest

from harness import assert_one_line_error, assert_usage_error, case, output, run

PROGRAM = "mimic-calibrate"
TIMEOUT_S = 120  # one calibration of the 13 photographs takes under a second
LEFT = [f"left{i:02d}.jpg" for i in range(1, 15) if i != 10]
BOARD = ["--board", "9x6", "--square", "0.025"]
DEVICE = "/dev/video0"  # the fake's path
EXIT_INTERRUPTED = 130


def copy_images(images, folder, names):
    """FOLDER (made) with copies of the photographs NAMES from IMAGES."""
    os.makedirs(folder, exist_ok=True)
    for name in names:
        shutil.copy(os.path.join(images, name), os.path.join(folder, name))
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


@pytest.fixture(scope="module")
def left_run(mimic_calibrate, opencv_images, tmp_path_factory):
    """The 13 photographs calibrated once: (their folder, the camera file, the
    finished process)."""
    missing = [name for name in LEFT if not os.path.isfile(os.path.join(opencv_images, name))]
    if missing:
        pytest.fail(f"--opencv-images={opencv_images}: no {', '.join(missing)} "
                    f"(Debian's opencv-doc)", pytrace=False)
    work = str(tmp_path_factory.mktemp("left_run"))
    left = copy_images(opencv_images, os.path.join(work, "left"), LEFT)
    out = os.path.join(work, "left_camera.yaml")
    return left, out, run(mimic_calibrate, left, "-o", out, *BOARD, timeout=TIMEOUT_S)


class CalibrateCliTest:
    @pytest.fixture(autouse=True)
    def given(self, mimic_calibrate, fake_camera_calibrate, opencv_images, data_dir, left_run,
              tmp_path):
        """The commands, the photographs calibrated, and this test's own folder."""
        self.calibrate, self.fake = mimic_calibrate, fake_camera_calibrate
        self.images = opencv_images
        self.left, self.out, self.left_run = left_run
        shipped = read_camera(os.path.join(data_dir, "cameras", "opencv_left_intrinsics.yml"))
        self.shipped_fx = shipped["camera_matrix"][0, 0]
        self.tmp_path = str(tmp_path)

    def run(self, *args, env=None, timeout=TIMEOUT_S):
        return run(self.calibrate, *args, env=env, timeout=timeout)

    def run_fake(self, fake_options, *args):
        return run(self.fake, *fake_options, "--", *args, timeout=TIMEOUT_S)

    def case_dir(self):
        return self.tmp_path

    def assert_nothing_written(self, path):
        assert not os.path.exists(path), f"{path} was written"
        assert not os.path.exists(path + ".tmp"), f"{path}.tmp left behind"

    # ---- the photographs ----------------------------------------------------

    def test_photographs_are_calibrated_and_written(self):
        result = self.left_run
        assert result.returncode == 0, output(result)
        assert result.stderr == ""
        for name in LEFT:
            assert f"{name}: board found\n" in result.stdout
        rms, views, (fx, fy, cx, cy) = printed(result.stdout)
        assert rms < 0.5
        assert [name for name, _ in views] == LEFT
        assert all(0 < error < 1.5 for _, error in views), views
        assert f"wrote {self.out}\n" in result.stdout
        assert abs(fx - self.shipped_fx) <= 0.01 * self.shipped_fx
        assert abs(fy - self.shipped_fx) <= 0.01 * self.shipped_fx
        assert abs(cx - 320) <= 40
        assert abs(cy - 240) <= 30

        camera = read_camera(self.out)
        assert (camera["image_width"], camera["image_height"]) == (640, 480)
        k = camera["camera_matrix"]
        assert k.shape == (3, 3)
        np.testing.assert_allclose(k, [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], atol=6e-4)
        assert camera["distortion_coefficients"].size == 5
        assert camera["nframes"] == 13
        assert (camera["board_width"], camera["board_height"]) == (9, 6)
        assert camera["square_size"] == pytest.approx(0.025, abs=5e-8)
        assert camera["avg_reprojection_error"] == pytest.approx(rms, abs=5e-5)
        np.testing.assert_allclose(camera["per_view_reprojection_errors"].ravel(),
                                   [error for _, error in views], atol=6e-5)
        assert camera["views"] == LEFT
        assert "left_camera.yaml.tmp" not in os.listdir(os.path.dirname(self.out))

    def test_quiet_prints_nothing(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(self.left, "-o", out, *BOARD, "--quiet")
        assert result.returncode == 0, output(result)
        assert (result.stdout, result.stderr) == ("", "")
        assert read_camera(out)["nframes"] == 13

    def test_images_without_the_board_are_said_and_left_out(self):
        folder = copy_images(self.images, os.path.join(self.case_dir(), "images"), LEFT[:6])
        blank = np.full((480, 640), 128, np.uint8)
        assert cv2.imwrite(os.path.join(folder, "left03b.png"), blank)
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(folder, "-o", out, *BOARD)
        assert result.returncode == 0, output(result)
        assert "left03b.png: no board\n" in result.stdout
        assert [name for name, _ in printed(result.stdout)[1]] == LEFT[:6]
        assert read_camera(out)["views"] == LEFT[:6]

    # ---- refusals: exit 1, one line, nothing written -----------------------------

    def test_two_board_images_are_too_few(self):
        folder = copy_images(self.images, os.path.join(self.case_dir(), "two"), LEFT[:2])
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(folder, "-o", out, *BOARD)
        assert_one_line_error(result, PROGRAM, folder, "only 2 views of the 9x6 board",
                              "at least 5", "--min-views", "nothing written")
        assert "left02.jpg: board found" in result.stdout
        self.assert_nothing_written(out)
        # --min-views lowers the bar, to 3 at the least.
        result = self.run(folder, "-o", out, *BOARD, "--min-views", 3)
        assert_one_line_error(result, PROGRAM, "only 2 views", "at least 3")
        self.assert_nothing_written(out)

    def test_an_error_above_the_limit_is_refused(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(self.left, "-o", out, *BOARD, "--max-rms", "0.1")
        assert_one_line_error(result, PROGRAM, "RMS reprojection error",
                              "above the limit of 0.100 px", "--max-rms",
                              "the worst view is left", "nothing written")
        # The figures are printed all the same, to find the bad view by.
        rms, views, _ = printed(result.stdout)
        assert rms > 0.1
        assert len(views) == 13
        assert "wrote" not in result.stdout
        self.assert_nothing_written(out)

    def test_an_image_of_another_size_is_named(self):
        folder = copy_images(self.images, os.path.join(self.case_dir(), "sizes"), LEFT[:5])
        small = cv2.resize(cv2.imread(os.path.join(self.images, LEFT[5])), (480, 360),
                           interpolation=cv2.INTER_AREA)
        assert cv2.imwrite(os.path.join(folder, "left06_small.png"), small)
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(folder, "-o", out, *BOARD)
        assert "left06_small.png: board found" in result.stdout
        assert_one_line_error(result, PROGRAM, "left06_small.png: 480x360", "left01.jpg is 640x480")
        self.assert_nothing_written(out)

    def test_a_missing_source_is_named(self):
        missing = os.path.join(self.case_dir(), "no_such_folder")
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(missing, "-o", out, *BOARD)
        assert_one_line_error(result, PROGRAM, f"{missing}: no such file or folder")
        assert result.stdout == ""
        self.assert_nothing_written(out)
        empty = os.path.join(self.case_dir(), "empty")
        os.makedirs(empty)
        assert_one_line_error(self.run(empty, "-o", out, *BOARD), PROGRAM,
                              f"{empty}: holds no images")

    def test_an_output_that_cannot_be_written_is_refused_first(self):
        out = os.path.join(self.case_dir(), "no_such_folder", "camera.yaml")
        result = self.run(self.left, "-o", out, *BOARD)
        assert_one_line_error(result, PROGRAM, out, "no such folder")
        assert result.stdout == "", "the images were read first"
        result = self.run(self.left, "-o", self.case_dir(), *BOARD)
        assert_one_line_error(result, PROGRAM, "is a folder")

    def test_show_without_a_display(self):
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run(self.left, "-o", out, *BOARD, "--show", env=env)
        assert_one_line_error(result, PROGRAM, "--show needs a window", "no display is available")
        assert result.stdout == ""
        self.assert_nothing_written(out)

    # ---- the command line ---------------------------------------------------------

    def test_help_and_version(self):
        result = self.run("--help")
        assert result.returncode == 0, output(result)
        assert result.stdout.startswith("usage: mimic-calibrate SOURCE -o FILE --board"), \
            result.stdout
        for option in ("--board", "--square", "--min-views", "--max-rms", "--show", "--views",
                       "--fps", "--size", "--camera-timeout", "--quiet", "Exit status"):
            assert option in result.stdout
        result = self.run("--version")
        assert result.returncode == 0, output(result)
        assert re.search(r"^mimic \d+\.\d+\.\d+ \(data: .+\)\n$", result.stdout)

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
            with case(name):
                result = self.run(*args)
                assert_usage_error(result, PROGRAM, fragment)
                self.assert_nothing_written(out)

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
            with case(signal=sig.name):
                process = subprocess.Popen([self.calibrate, folder, "-o", out, *BOARD],
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                           text=True)
                first = process.stdout.readline()
                assert "board found" in first
                assert process.poll() is None, ("mimic-calibrate ended before it could be "
                                                "interrupted")
                process.send_signal(sig)
                stdout, stderr = process.communicate(timeout=TIMEOUT_S)
                assert process.returncode == EXIT_INTERRUPTED, stderr
                assert "mimic-calibrate: interrupted; nothing written" in stderr
                assert "wrote" not in stdout
                self.assert_nothing_written(out)

    # ---- a video: its views are chosen -------------------------------------------

    def test_video_views_are_the_board_held_still_somewhere_new(self):
        video = os.path.join(self.case_dir(), "boards.avi")
        writer = cv2.VideoWriter(video, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
        assert writer.isOpened()
        for name in LEFT:
            image = cv2.imread(os.path.join(self.left, name))
            for _ in range(4):  # held for 4 frames
                writer.write(image)
        writer.release()
        out = os.path.join(self.case_dir(), "camera.yaml")
        # Of the 13, 9 are far enough apart from one another (left09 is near left01, left12
        # to left14 near one another): 8 asked for.
        result = self.run(video, "-o", out, *BOARD, "--views", 8)
        assert result.returncode == 0, output(result)
        taken = re.findall(r"^view (\d+) of 8: frame (\d+)$", result.stdout, re.MULTILINE)
        assert [int(n) for n, _ in taken] == list(range(1, 9))
        # Each photograph at most once: frames 4k .. 4k+3 show photograph k.
        photos = [int(frame) // 4 for _, frame in taken]
        assert len(set(photos)) == 8, photos
        camera = read_camera(out)
        assert camera["nframes"] == 8
        assert camera["avg_reprojection_error"] < 0.5
        assert abs(camera["camera_matrix"][0, 0] - self.shipped_fx) <= 0.02 * self.shipped_fx

    # ---- live, through the fake camera -------------------------------------------

    def fake_options(self, *extra):
        return ["--frames", self.left, "--hold", "10", "--fps", "30", *extra]

    def test_fake_camera_views_are_taken_by_themselves(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD, "--views", 8,
                               "--camera-timeout", "0.5")
        assert result.returncode == 0, output(result)
        assert f"mimic-calibrate: camera {DEVICE} (Fake Camera, 640x480 GREY" in result.stderr
        taken = re.findall(r"^view (\d+) of 8: frame (\d+)$", result.stdout, re.MULTILINE)
        assert [int(n) for n, _ in taken] == list(range(1, 9)), result.stdout
        # Every view a different photograph: the fake shows photograph k in frames 10k .. 10k+9.
        photos = [int(frame) // 10 % len(LEFT) for _, frame in taken]
        assert len(set(photos)) == 8, photos
        rms, views, _ = printed(result.stdout)
        assert rms < 0.5
        assert [name for name, _ in views] == [f"frame {frame}" for _, frame in taken]
        camera = read_camera(out)
        assert camera["nframes"] == 8
        assert abs(camera["camera_matrix"][0, 0] - self.shipped_fx) <= 0.02 * self.shipped_fx

    def test_fake_camera_going_quiet_calibrates_the_views_taken(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        # 8 photographs, then nothing: fewer than the 15 views asked for.
        result = self.run_fake(self.fake_options("--stop-after", 80), DEVICE, "-o", out, *BOARD,
                               "--camera-timeout", "0.5")
        assert result.returncode == 0, output(result)
        assert re.search(rf"{DEVICE}: no frame for 500 ms \(camera stopped "
                         r"delivering\); calibrating the [5-8] views taken", result.stderr)
        assert read_camera(out)["nframes"] in range(5, 9)

    def test_fake_camera_going_quiet_with_too_few_views_writes_nothing(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run_fake(self.fake_options("--stop-after", 25), DEVICE, "-o", out, *BOARD,
                               "--camera-timeout", "0.5", "--quiet")
        assert result.returncode == 1, output(result)
        errors = [line for line in result.stderr.splitlines()
                  if line.startswith(f"{PROGRAM}: error: ")]
        assert len(errors) == 1, result.stderr
        assert re.search(r"only [0-3] views? of the 9x6 board, at least 5 needed", errors[0])
        self.assert_nothing_written(out)

    def test_fake_camera_interrupted_calibrates_the_views_taken(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        process = subprocess.Popen([self.fake, *self.fake_options(), "--", DEVICE, "-o", out,
                                    *BOARD],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lines = []
        while not lines or not lines[-1].startswith("view 6 of 15"):
            line = process.stdout.readline()
            assert line, "the fake run ended before 6 views"
            lines.append(line)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=TIMEOUT_S)
        assert process.returncode == 0, f"{stdout}\n{stderr}"
        assert f"wrote {out}" in stdout
        assert read_camera(out)["nframes"] in (6, 7)

    def test_fake_camera_preview_window_space_takes_a_view_and_q_finishes(self, virtual_display):
        process = None
        try:
            env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
            env["DISPLAY"] = virtual_display
            out = os.path.join(self.case_dir(), "camera.yaml")
            process = subprocess.Popen([self.fake, *self.fake_options(), "--", DEVICE, "-o", out,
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
                assert time.monotonic() - start < 30, "no 6 views in 30 s"
                time.sleep(0.05)
            press_until("q", lambda: process.poll() is not None)
            process.wait(timeout=TIMEOUT_S)
            reader.join()
            stderr = process.stderr.read()
        finally:
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
        stdout = "".join(lines)
        assert process.returncode == 0, f"{stdout}\n{stderr}"
        taken = re.findall(r"^view (\d+) of 15: frame \d+( \(space\))?$", stdout, re.MULTILINE)
        assert any(space for _, space in taken), stdout
        assert len(taken) < 15, "q did not end the capture"
        assert read_camera(out)["nframes"] == len(taken)

    def test_fake_camera_faults_and_options(self):
        out = os.path.join(self.case_dir(), "camera.yaml")
        result = self.run_fake(self.fake_options(), "/dev/video1", "-o", out, *BOARD)
        assert_one_line_error(result, PROGRAM, "/dev/video1: no such device")
        self.assert_nothing_written(out)
        result = self.run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD, "--views", 4)
        assert_usage_error(result, PROGRAM, "--views 4 is below --min-views 5")
        result = self.run_fake(self.fake_options(), DEVICE, "-o", out, *BOARD,
                               "--size", "640x480junk")
        assert_usage_error(result, PROGRAM, "--size")

