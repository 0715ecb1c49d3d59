"""mimic-track on a live camera: a fake V4L2 camera (tests/fake_camera_track.cc,
mimic-track's own code with the fake behind the V4L2 seam) plays the seed_arm
sequence on the real clock; and a real camera when MIMIC_TEST_CAMERA names one.

Checks: tracking the whole sequence at 30 fps is as accurate as from its files
(--files-track, the same tracker on the files) with drops and latency in
stats.csv; a camera faster than the tracker drops frames, counted and with
bounded latency; every camera fault gives its one-line error and exit code,
and the outputs written before it are complete; --list-cameras; --show and
--init-click refuse to start without a display.
"""

import glob
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from harness import assert_complete_csvs, case, evaluate_means, output, read_text, run, write_text
from mimic_analysis import csv_files

TIMEOUT_S = 120
DEVICE = "/dev/video0"  # the fake's path
OUTPUTS = ("joints.csv", "motion.csv", "poses.csv", "stats.csv")
ERROR_PREFIX = "mimic-track: error: "  # of the one line a refusal or fault writes
# Exit codes (mimic-track --help).
EXIT_STOPPED, EXIT_DISCONNECTED, EXIT_INTERRUPTED = 3, 4, 130
# The live run may differ from the file run only by the frames it drops.
SAME_AS_FILES_MM = 0.05


def frames_accounted(stats):
    """The camera frames a stats.csv being written accounts for so far: up to its
    last complete row's frame, tracked or dropped before it."""
    if not os.path.exists(stats):
        return 0
    rows = read_text(stats).split("\n")[1:-1]  # no header, no partial last line
    return int(rows[-1].split(",", 1)[0]) + 1 if rows else 0


def run_fake(fake, track):
    """The fake camera's command line FAKE running mimic-track's TRACK."""
    return run(*fake, "--", *track, timeout=TIMEOUT_S)


class LiveCameraTest:
    @pytest.fixture(autouse=True)
    def given(self, fake_camera_track, mimic_track, seed_arm_sequence, seed_arm_track,
              analysis_scripts, tmp_path):
        """The fake camera, mimic-track, seed_arm and its track from the files, and this
        test's own folder."""
        self.fake, self.track = fake_camera_track, mimic_track
        self.seq, self.files_track = seed_arm_sequence, seed_arm_track
        self.evaluate_py = os.path.join(analysis_scripts, "evaluate.py")
        self.tmp_path = str(tmp_path)

    def case_dir(self):
        return self.tmp_path

    def write(self, name, text):
        return write_text(os.path.join(self.tmp_path, name), text)

    def fake_args(self, frames=None, fps=30, formats="YUYV", extra=()):
        args = [self.fake, "--frames", self.seq, "--fps", str(fps), "--formats", formats]
        if frames is not None:
            args += ["--first", str(frames), "--stop-after", str(frames)]
        return args + list(extra)

    def track_args(self, out, *extra, timeout=0.5):
        seq = self.seq
        return [DEVICE, "-o", out, "--camera", os.path.join(seq, "camera.yaml"),
                "--model", os.path.join(seq, "model.yaml"),
                "--init", os.path.join(seq, "init.yaml"),
                "--camera-timeout", str(timeout), "--quiet", *extra]

    def evaluate(self, out, *limits):
        """evaluate.py's process and its per-joint means in mm."""
        return evaluate_means(self.evaluate_py, out, self.seq, *limits, timeout=TIMEOUT_S)

    def out(self):
        return os.path.join(self.case_dir(), "out")

    def assert_complete_outputs(self, out):
        """No partial line in any file, every frame in every file; returns stats.csv."""
        frames = assert_complete_csvs(out, OUTPUTS)
        for name in OUTPUTS:
            assert frames[name] == frames["stats.csv"], name
        return csv_files.read_stats(os.path.join(out, "stats.csv"))

    def assert_live_stats(self, stats):
        """Capture times rise, latencies are finite and positive, and every camera
        frame is either a row or counted as dropped before one."""
        capture = stats["capture_time"]
        assert np.all(np.diff(capture) > 0), "capture_time does not rise"
        assert np.all(np.isfinite(stats["latency_ms"]))
        assert np.all(stats["latency_ms"] > 0)
        dropped = stats["dropped"].astype(int)
        assert int(stats.frames[-1]) + 1 == len(stats) + int(dropped.sum())
        assert np.all(stats.frames[1:] - stats.frames[:-1] - 1 == dropped[1:])

    def assert_camera_error(self, result, code, *fragments):
        assert result.returncode == code, output(result)
        errors = [line for line in result.stderr.splitlines() if line.startswith(ERROR_PREFIX)]
        assert len(errors) == 1, result.stderr
        for fragment in fragments:
            assert fragment in errors[0]

    # ---- tracking live ------------------------------------------------------

    def test_seed_arm_at_30_fps_is_as_accurate_as_from_files(self, capsys):
        out = self.out()
        start = time.monotonic()
        result = run_fake(self.fake_args(frames=400), self.track_args(out))
        seconds = time.monotonic() - start
        # The fake goes quiet after the sequence: the camera-stopped ending.
        self.assert_camera_error(result, EXIT_STOPPED, "no frame for 500 ms")
        assert seconds > 400 / 30, "faster than the camera: frames were queued?"
        stats = self.assert_complete_outputs(out)
        self.assert_live_stats(stats)
        assert int(stats.frames[-1]) == 399
        assert set(stats["status"]) == {"ok"}
        live, live_means = self.evaluate(out, "--max-lost", "0", "--max-dropped", "20")
        assert live.returncode == 0, output(live)
        files, file_means = self.evaluate(self.files_track)
        assert files.returncode == 0, output(files)
        for joint, mean in file_means.items():
            assert abs(live_means[joint] - mean) < SAME_AS_FILES_MM, \
                f"{joint}: {live_means[joint]:.3f} mm live, {mean:.3f} from files"
        latency = np.median(stats["latency_ms"])
        assert latency < 1000 / 30, "median latency above a frame period"
        with capsys.disabled():  # the figures, shown in the log of a passing run too
            print(f"\nlive seed_arm at 30 fps: {len(stats)} frames tracked, "
                  f"{int(stats['dropped'].sum())} dropped, latency median {latency:.1f} ms, "
                  f"max {stats['latency_ms'].max():.1f} ms; means "
                  + ", ".join(f"{j} {m:.3f} (files {file_means[j]:.3f})"
                              for j, m in live_means.items()) + " mm", file=sys.stderr)

    def test_mjpeg_camera_tracks_within_the_jpeg_error(self):
        out = self.out()
        result = run_fake(self.fake_args(frames=120, formats="MJPG"), self.track_args(out))
        self.assert_camera_error(result, EXIT_STOPPED)
        self.assert_live_stats(self.assert_complete_outputs(out))
        live, means = self.evaluate(out, "--first", "120", "--max-lost", "0", "--max-mean", "all=1")
        assert live.returncode == 0, output(live)

    def test_camera_faster_than_the_tracker_drops_frames_with_bounded_latency(self):
        out = self.out()
        # 700 fps: a frame every 1.4 ms against about 3.5 ms of tracking, so
        # every frame tracked has some dropped before it (at 300 fps, once
        # tracking took 3.5 ms instead of 8, three quarters of the frames had
        # none; at 200 fps, with 8 ms instead of 10, a third; at 400 fps with
        # 10 ms, the motion between the frames tracked was large enough, on a
        # busy machine, to cost searches and lose frames). The first frame is
        # held (the person still) while the tracker initialises.
        result = run_fake(self.fake_args(extra=["--first", "300", "--hold-first", "200",
                                                "--stop-after", "500"], fps=700),
                          self.track_args(out))
        self.assert_camera_error(result, EXIT_STOPPED)
        stats = self.assert_complete_outputs(out)
        self.assert_live_stats(stats)
        # Once the arm moves (a still arm tracks in a few iterations, faster),
        # until the last frame (none come after it to drop).
        dropped = stats["dropped"][stats.frames > 210][:-1]
        # About 50 idle, fewer on a busy machine (5 with a fuzzer running
        # beside ctest -j2 on 2 cores).
        assert len(dropped) > 3
        # All of them but for a frame the capture thread, descheduled on a busy
        # machine, had not replaced yet.
        assert np.mean(dropped > 0) > 0.9, "a slow tracker saw every frame"
        assert dropped.sum() > len(dropped), "the drop count does not grow"
        # Never a queue: the newest frame is tracked, so capture to estimate is
        # the tracking time plus at most about one frame period.
        waited = stats["latency_ms"][1:] - stats["ms"][1:]
        assert np.median(waited) < 5, "frames wait before they are tracked"
        assert np.percentile(waited, 95) < 25  # a busy machine delays some
        # The newest frame is a whole frame, still trackable. (On a machine
        # busy enough to track at half speed, the motion between the frames
        # tracked doubles and a few may be lost: a tracker's limit, not the
        # capture's.)
        lost = np.mean(np.asarray(stats["status"]) == "lost")
        assert lost <= 0.1, f"{lost:.0%} of the frames lost: the frames tracked are not the newest"
        assert f"{int(stats['dropped'].sum())} dropped" in result.stderr

    def test_corrupt_jpeg_frame_is_skipped_and_tracking_goes_on(self):
        out = self.out()
        result = run_fake(self.fake_args(frames=20, formats="MJPG", extra=["--corrupt-frame", "8"]),
                          self.track_args(out))
        self.assert_camera_error(result, EXIT_STOPPED)
        stats = self.assert_complete_outputs(out)
        status = dict(zip(stats.frames.tolist(), stats["status"]))
        assert status.get(8) == "skipped", status
        assert "JPEG frame cannot be decoded" in result.stderr
        assert int(stats.frames[-1]) == 19

    # ---- faults -------------------------------------------------------------

    def test_camera_that_stops_delivering_ends_with_its_code(self):
        out = self.out()
        result = run_fake(self.fake_args(frames=30), self.track_args(out))
        self.assert_camera_error(result, EXIT_STOPPED,
                                 f"{DEVICE}: no frame for 500 ms (camera stopped delivering)")
        stats = self.assert_complete_outputs(out)
        assert int(stats.frames[-1]) == 29

    def test_unplugged_camera_ends_with_its_code(self):
        out = self.out()
        result = run_fake(self.fake_args(extra=["--first", "60", "--vanish-after", "30"]),
                          self.track_args(out))
        self.assert_camera_error(result, EXIT_DISCONNECTED, f"{DEVICE}: disconnected")
        stats = self.assert_complete_outputs(out)
        assert int(stats.frames[-1]) == 29
        assert "frames ->" in result.stderr

    def interrupt(self, sig, fake_extra, frames_before=10, timeout=5):
        """Runs the fake camera, sends SIG once stats.csv accounts for FRAMES_BEFORE
        camera frames, tracked or dropped (or after 1 s when FRAMES_BEFORE is 0);
        asserts a prompt exit 130; returns (stderr, output folder)."""
        out = os.path.join(self.case_dir(), sig.name + "_" + str(frames_before))
        process = subprocess.Popen(
            [*self.fake_args(extra=fake_extra), "--", *self.track_args(out, timeout=timeout)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stats = os.path.join(out, "stats.csv")
        try:
            start = time.monotonic()
            while process.poll() is None and time.monotonic() - start < 60:
                if frames_before == 0 and time.monotonic() - start > 1:
                    break
                # Frames, not rows: a busy machine drops some while the first initialises.
                if frames_before and frames_accounted(stats) >= frames_before:
                    break
                time.sleep(0.02)
            time.sleep(0.3 if frames_before else 0)  # a quiet camera is now waited for
            assert process.poll() is None, "ended before it could be interrupted"
            process.send_signal(sig)
            start = time.monotonic()
            _, stderr = process.communicate(timeout=TIMEOUT_S)
            # Well before the camera timeout: the wait for the camera is woken.
            assert time.monotonic() - start < min(2, timeout / 2), "slow to stop"
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        assert process.returncode == EXIT_INTERRUPTED, stderr
        return stderr, out

    def test_signals_stop_cleanly(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            with case(signal=sig.name):
                stderr, out = self.interrupt(sig, ["--first", "60"])
                assert "frames before the interruption" in stderr
                self.assert_live_stats(self.assert_complete_outputs(out))

    def test_signal_while_the_camera_is_quiet(self):
        stderr, out = self.interrupt(signal.SIGTERM, ["--first", "15", "--stop-after", "15"],
                                     frames_before=15, timeout=20)
        assert "frames before the interruption" in stderr
        stats = self.assert_complete_outputs(out)
        self.assert_live_stats(stats)
        assert int(stats.frames[-1]) == 14  # all 15 tracked or dropped

    def test_signal_before_the_first_frame(self):
        stderr, out = self.interrupt(signal.SIGINT, ["--first", "5", "--stop-after", "0"],
                                     frames_before=0, timeout=20)
        assert "interrupted before the first frame; nothing written" in stderr
        assert not os.path.exists(os.path.join(out, "stats.csv"))

    def test_corrupt_first_frames_are_waited_out(self):
        out = self.out()
        result = run_fake(self.fake_args(frames=20, formats="MJPG", extra=["--corrupt-frame", "0"]),
                          self.track_args(out))
        self.assert_camera_error(result, EXIT_STOPPED)
        stats = self.assert_complete_outputs(out)
        # A readable frame initialises (the next, unless a busy machine dropped it).
        assert int(stats.frames[0]) >= 1

    def assert_refused_to_open(self, fake_extra, *fragments, track_extra=()):
        out = self.out()
        result = run_fake(self.fake_args(frames=5, extra=fake_extra),
                          self.track_args(out, *track_extra))
        self.assert_camera_error(result, 1, *fragments)
        assert result.stderr.count("\n") == 1, result.stderr
        assert not os.path.exists(os.path.join(out, "stats.csv")), "outputs started"

    def test_missing_device(self):
        self.assert_refused_to_open(["--path", "/dev/video7"], f"{DEVICE}: no such device")

    def test_busy_device(self):
        self.assert_refused_to_open(["--busy"], f"{DEVICE}: busy (another program uses it)")

    def test_not_a_capture_device(self):
        self.assert_refused_to_open(["--not-capture"], f"{DEVICE}: not a video capture device")

    def test_format_the_camera_cannot_deliver(self):
        self.assert_refused_to_open(["--formats", "RGB3,H264"],
                                    f"{DEVICE}: delivers none of GREY, YUYV, MJPG (it offers: "
                                    "RGB3, H264)")
        self.assert_refused_to_open(["--formats", "YUYV", "--refuse", "YUYV"],
                                    f"{DEVICE}: delivers none of GREY, YUYV, MJPG")

    def test_half_size_camera_uses_the_calibration_scaled(self):
        out = self.out()
        # init.yaml's pixels at half size (pixel centres at integer coordinates).
        init = re.sub(r"^(\s*[uv]: )(\S+)$",
                      lambda m: f"{m.group(1)}{(float(m.group(2)) + 0.5) * 0.5 - 0.5!r}",
                      read_text(os.path.join(self.seq, "init.yaml")), flags=re.MULTILINE)
        init_path = self.write("init_half.yaml", init)
        args = self.track_args(out)
        args[args.index("--init") + 1] = init_path
        args.remove("--quiet")
        result = run_fake(self.fake_args(frames=60, extra=["--scale", "0.5"]), args)
        self.assert_camera_error(result, EXIT_STOPPED)
        assert "is calibrated for 640x480: scaled to the camera's 320x240" in result.stderr
        self.assert_live_stats(self.assert_complete_outputs(out))
        # Half the pixels: within a few millimetres still.
        live, _ = self.evaluate(out, "--first", "60", "--max-lost", "0", "--max-mean", "all=3")
        assert live.returncode == 0, output(live)

    def test_size_of_another_aspect_ratio(self):
        out = self.out()
        result = run_fake([self.fake, "--size", "320x200"], self.track_args(out))
        self.assert_camera_error(result, 1, f"{DEVICE}: delivers 320x200, but",
                                 "is calibrated for 640x480, another aspect ratio")
        assert not os.path.exists(os.path.join(out, "stats.csv"))

    def test_real_missing_device_names_it(self):
        result = subprocess.run([self.track, "/dev/video97", "-o",
                                 self.out(), "--camera", os.path.join(self.seq, "camera.yaml"),
                                 "--model", os.path.join(self.seq, "model.yaml"),
                                 "--init", os.path.join(self.seq, "init.yaml")],
                                capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assert_camera_error(result, 1, "/dev/video97: no such device")

    # ---- listing and windows -------------------------------------------------

    def test_list_cameras(self):
        result = run_fake([self.fake, "--formats", "YUYV,MJPG"], ["--list-cameras"])
        assert result.returncode == 0, output(result)
        assert result.stdout == f"{DEVICE}: Fake Camera; YUYV 640x480@30fps; MJPG 640x480@30fps\n"
        none = run_fake([self.fake, "--no-cameras"], ["--list-cameras"])
        assert none.returncode == 1, output(none)
        assert none.stderr == "mimic-track: no cameras found (no /dev/video* device)\n"

    def test_list_cameras_on_this_machine(self):
        result = subprocess.run([self.track, "--list-cameras"], capture_output=True, text=True,
                                timeout=TIMEOUT_S)
        if glob.glob("/dev/video[0-9]*"):
            assert result.returncode == 0, output(result)
            assert result.stdout.startswith("/dev/video"), output(result)
        else:
            assert result.returncode == 1, output(result)
            assert "no cameras found" in result.stderr

    def test_windows_need_a_display(self):
        for env_display in ({}, {"DISPLAY": ":97"}):
            env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
            env.update(env_display)
            for option in ("--show", "--init-click"):
                with case(option=option, display=env_display):
                    start = time.monotonic()
                    result = subprocess.run([*self.fake_args(frames=5), "--",
                                             *self.track_args(self.out(), option)],
                                            capture_output=True, text=True, timeout=30, env=env)
                    assert time.monotonic() - start < 10
                    self.assert_camera_error(result, 1, f"{option} needs a window, but no display "
                                             "is available")

    # ---- a real camera ------------------------------------------------------

    def test_real_camera_named_by_MIMIC_TEST_CAMERA(self, capsys):
        device = os.environ.get("MIMIC_TEST_CAMERA", "")
        if not device:
            pytest.skip("MIMIC_TEST_CAMERA is not set: the real-camera test did not run "
                        "(MIMIC_TEST_CAMERA=/dev/video0 ctest -R live.cli runs it)")
        listed = subprocess.run([self.track, "--list-cameras"], capture_output=True, text=True,
                                timeout=TIMEOUT_S)
        assert listed.returncode == 0, output(listed)
        assert (device + ": ") in listed.stdout
        out = self.out()
        # The seed's 640x480 calibration (scaled to the camera's size when its
        # aspect ratio is 4:3); --min-gradient 0 so that any scene gives the
        # model observation points.
        result = subprocess.run([self.track, device, "-o", out,
                                 "--camera", os.path.join(self.seq, "camera.yaml"),
                                 "--model", os.path.join(self.seq, "model.yaml"),
                                 "--init", os.path.join(self.seq, "init.yaml"),
                                 "--min-gradient", "0", "--max-frames", "60", "--quiet"],
                                capture_output=True, text=True, timeout=TIMEOUT_S)
        # The scene is not the model's arm: what matters is that frames arrive
        # in order with their timing, whatever the tracker makes of them.
        assert result.returncode == 0, output(result)
        stats = self.assert_complete_outputs(out)
        assert len(stats) == 60
        self.assert_live_stats(stats)
        with capsys.disabled():
            print(f"\nreal camera {device}: 60 frames, {int(stats['dropped'].sum())} dropped, "
                  f"latency median {np.median(stats['latency_ms']):.1f} ms", file=sys.stderr)

