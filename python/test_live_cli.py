#!/usr/bin/python3
"""mimic-track on a live camera: a fake V4L2 camera (tests/fake_camera_track.cc,
mimic-track's own code with the fake behind the V4L2 seam) plays the seed_arm
sequence on the real clock; and a real camera when MIMIC_TEST_CAMERA names one.

  test_live_cli.py --fake build/bin/fake_camera_track --track build/bin/mimic-track
      --sequence build/sequences/seed_arm --files-track build/tracks/seed_arm
      --evaluate python/evaluate.py --tmp build/python/tmp/live_cli [unittest options]

Checks: tracking the whole sequence at 30 fps is as accurate as from its files
(--files-track, the same tracker on the files) with drops and latency in
stats.csv; a camera faster than the tracker drops frames, counted and with
bounded latency; every camera fault gives its one-line error and exit code,
and the outputs written before it are complete; --list-cameras; --show and
--init-click refuse to start without a display.
"""

import argparse
import glob
import os
import re
import signal
import subprocess
import sys
import time
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output, read_text  # noqa: E402
import mimic_csv  # noqa: E402

FAKE = TRACK = SEQ = FILES_TRACK = EVALUATE = WORK = None  # set by main()
TIMEOUT_S = 120
DEVICE = "/dev/video0"  # the fake's path
OUTPUTS = ("joints.csv", "motion.csv", "poses.csv", "stats.csv")
ERROR_PREFIX = "mimic-track: error: "
# Exit codes (mimic-track --help).
EXIT_STOPPED, EXIT_DISCONNECTED, EXIT_INTERRUPTED = 3, 4, 130
# The live run may differ from the file run only by the frames it drops.
SAME_AS_FILES_MM = 0.05


def fake_args(frames=None, fps=30, formats="YUYV", extra=()):
    args = [FAKE, "--frames", SEQ, "--fps", str(fps), "--formats", formats]
    if frames is not None:
        args += ["--first", str(frames), "--stop-after", str(frames)]
    return args + list(extra)


def track_args(out, *extra, timeout=0.5):
    return [DEVICE, "-o", out, "--camera", os.path.join(SEQ, "camera.yaml"),
            "--model", os.path.join(SEQ, "model.yaml"), "--init", os.path.join(SEQ, "init.yaml"),
            "--camera-timeout", str(timeout), "--quiet", *extra]


def run_fake(fake, track):
    return subprocess.run([*fake, "--", *track], capture_output=True, text=True,
                          timeout=TIMEOUT_S)


def evaluate(out, *limits):
    """evaluate.py's process and its per-joint means in mm."""
    return cli_testing.evaluate_means(EVALUATE, out, SEQ, *limits, timeout=TIMEOUT_S)


class LiveCameraTest(cli_testing.CaseFiles, unittest.TestCase):
    def out(self):
        return os.path.join(self.case_dir(), "out")

    def assertCompleteOutputs(self, out):
        """No partial line in any file, every frame in every file; returns stats.csv."""
        frames = cli_testing.assert_complete_csvs(self, out, OUTPUTS)
        for name in OUTPUTS:
            self.assertEqual(frames[name], frames["stats.csv"], name)
        return mimic_csv.read_stats(os.path.join(out, "stats.csv"))

    def assertLiveStats(self, stats):
        """Capture times rise, latencies are finite and positive, and every camera
        frame is either a row or counted as dropped before one."""
        capture = stats["capture_time"]
        self.assertTrue(np.all(np.diff(capture) > 0), "capture_time does not rise")
        self.assertTrue(np.all(np.isfinite(stats["latency_ms"])))
        self.assertTrue(np.all(stats["latency_ms"] > 0))
        dropped = stats["dropped"].astype(int)
        self.assertEqual(int(stats.frames[-1]) + 1, len(stats) + int(dropped.sum()))
        self.assertTrue(np.all(stats.frames[1:] - stats.frames[:-1] - 1 == dropped[1:]))

    def assertCameraError(self, result, code, *fragments):
        self.assertEqual(result.returncode, code, output(result))
        errors = [line for line in result.stderr.splitlines() if line.startswith(ERROR_PREFIX)]
        self.assertEqual(len(errors), 1, result.stderr)
        for fragment in fragments:
            self.assertIn(fragment, errors[0])

    # ---- tracking live ------------------------------------------------------

    def test_seed_arm_at_30_fps_is_as_accurate_as_from_files(self):
        out = self.out()
        start = time.monotonic()
        result = run_fake(fake_args(frames=400), track_args(out))
        seconds = time.monotonic() - start
        # The fake goes quiet after the sequence: the camera-stopped ending.
        self.assertCameraError(result, EXIT_STOPPED, "no frame for 500 ms")
        self.assertGreater(seconds, 400 / 30, "faster than the camera: frames were queued?")
        stats = self.assertCompleteOutputs(out)
        self.assertLiveStats(stats)
        self.assertEqual(int(stats.frames[-1]), 399)
        self.assertEqual(set(stats["status"]), {"ok"})
        live, live_means = evaluate(out, "--max-lost", "0", "--max-dropped", "20")
        self.assertEqual(live.returncode, 0, output(live))
        files, file_means = evaluate(FILES_TRACK)
        self.assertEqual(files.returncode, 0, output(files))
        for joint, mean in file_means.items():
            self.assertLess(abs(live_means[joint] - mean), SAME_AS_FILES_MM,
                            f"{joint}: {live_means[joint]:.3f} mm live, {mean:.3f} from files")
        latency = np.median(stats["latency_ms"])
        self.assertLess(latency, 1000 / 30, "median latency above a frame period")
        print(f"\nlive seed_arm at 30 fps: {len(stats)} frames tracked, "
              f"{int(stats['dropped'].sum())} dropped, latency median {latency:.1f} ms, "
              f"max {stats['latency_ms'].max():.1f} ms; means "
              + ", ".join(f"{j} {m:.3f} (files {file_means[j]:.3f})"
                          for j, m in live_means.items()) + " mm", file=sys.stderr)

    def test_mjpeg_camera_tracks_within_the_jpeg_error(self):
        out = self.out()
        result = run_fake(fake_args(frames=120, formats="MJPG"), track_args(out))
        self.assertCameraError(result, EXIT_STOPPED)
        self.assertLiveStats(self.assertCompleteOutputs(out))
        live, means = evaluate(out, "--first", "120", "--max-lost", "0", "--max-mean", "all=1")
        self.assertEqual(live.returncode, 0, output(live))

    def test_camera_faster_than_the_tracker_drops_frames_with_bounded_latency(self):
        out = self.out()
        # 400 fps: a frame every 2.5 ms against about 6.5 ms of tracking, so
        # every frame tracked has some dropped before it. The first frame is
        # held (the person still) while the tracker initialises.
        result = run_fake(fake_args(extra=["--first", "300", "--hold-first", "200",
                                           "--stop-after", "500"], fps=400),
                          track_args(out))
        self.assertCameraError(result, EXIT_STOPPED)
        stats = self.assertCompleteOutputs(out)
        self.assertLiveStats(stats)
        # Once the arm moves (a still arm tracks in a few iterations, faster),
        # until the last frame (none come after it to drop).
        dropped = stats["dropped"][stats.frames > 210][:-1]
        self.assertGreater(len(dropped), 15)  # about 50 idle, fewer on a busy machine
        # All of them but for a frame the capture thread, descheduled on a busy
        # machine, had not replaced yet.
        self.assertGreater(np.mean(dropped > 0), 0.9, "a slow tracker saw every frame")
        self.assertGreater(dropped.sum(), len(dropped), "the drop count does not grow")
        # Never a queue: the newest frame is tracked, so capture to estimate is
        # the tracking time plus at most about one frame period.
        waited = stats["latency_ms"][1:] - stats["ms"][1:]
        self.assertLess(np.median(waited), 5, "frames wait before they are tracked")
        self.assertLess(np.percentile(waited, 95), 25)  # a busy machine delays some
        self.assertNotIn("lost", stats["status"], "the newest frame is still trackable")
        self.assertIn(f"{int(stats['dropped'].sum())} dropped", result.stderr)

    def test_corrupt_jpeg_frame_is_skipped_and_tracking_goes_on(self):
        out = self.out()
        result = run_fake(fake_args(frames=20, formats="MJPG", extra=["--corrupt-frame", "8"]),
                          track_args(out))
        self.assertCameraError(result, EXIT_STOPPED)
        stats = self.assertCompleteOutputs(out)
        status = dict(zip(stats.frames.tolist(), stats["status"]))
        self.assertEqual(status.get(8), "skipped", status)
        self.assertIn("JPEG frame cannot be decoded", result.stderr)
        self.assertEqual(int(stats.frames[-1]), 19)

    # ---- faults -------------------------------------------------------------

    def test_camera_that_stops_delivering_ends_with_its_code(self):
        out = self.out()
        result = run_fake(fake_args(frames=30), track_args(out))
        self.assertCameraError(result, EXIT_STOPPED,
                               f"{DEVICE}: no frame for 500 ms (camera stopped delivering)")
        stats = self.assertCompleteOutputs(out)
        self.assertEqual(int(stats.frames[-1]), 29)

    def test_unplugged_camera_ends_with_its_code(self):
        out = self.out()
        result = run_fake(fake_args(extra=["--first", "60", "--vanish-after", "30"]),
                          track_args(out))
        self.assertCameraError(result, EXIT_DISCONNECTED, f"{DEVICE}: disconnected")
        stats = self.assertCompleteOutputs(out)
        self.assertEqual(int(stats.frames[-1]), 29)
        self.assertIn("frames ->", result.stderr)

    def interrupt(self, sig, fake_extra, rows_before=10, timeout=5):
        """Runs the fake camera, sends SIG once stats.csv has ROWS_BEFORE rows (or
        after 1 s when ROWS_BEFORE is 0); asserts a prompt exit 130; returns
        (stderr, output folder)."""
        out = os.path.join(self.case_dir(), sig.name + "_" + str(rows_before))
        process = subprocess.Popen(
            [*fake_args(extra=fake_extra), "--", *track_args(out, timeout=timeout)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stats = os.path.join(out, "stats.csv")
        try:
            start = time.monotonic()
            while process.poll() is None and time.monotonic() - start < 60:
                if rows_before == 0 and time.monotonic() - start > 1:
                    break
                if (rows_before and os.path.exists(stats)
                        and read_text(stats).count("\n") > rows_before):
                    break
                time.sleep(0.02)
            time.sleep(0.3 if rows_before else 0)  # a quiet camera is now waited for
            self.assertIsNone(process.poll(), "ended before it could be interrupted")
            process.send_signal(sig)
            start = time.monotonic()
            _, stderr = process.communicate(timeout=TIMEOUT_S)
            # Well before the camera timeout: the wait for the camera is woken.
            self.assertLess(time.monotonic() - start, min(2, timeout / 2), "slow to stop")
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        self.assertEqual(process.returncode, EXIT_INTERRUPTED, stderr)
        return stderr, out

    def test_signals_stop_cleanly(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            with self.subTest(signal=sig.name):
                stderr, out = self.interrupt(sig, ["--first", "60"])
                self.assertIn("frames before the interruption", stderr)
                self.assertLiveStats(self.assertCompleteOutputs(out))

    def test_signal_while_the_camera_is_quiet(self):
        stderr, out = self.interrupt(signal.SIGTERM, ["--first", "15", "--stop-after", "15"],
                                     rows_before=14, timeout=20)
        self.assertIn("frames before the interruption", stderr)
        stats = self.assertCompleteOutputs(out)
        self.assertLiveStats(stats)
        self.assertEqual(int(stats.frames[-1]), 14)  # all 15 tracked or dropped

    def test_signal_before_the_first_frame(self):
        stderr, out = self.interrupt(signal.SIGINT, ["--first", "5", "--stop-after", "0"],
                                     rows_before=0, timeout=20)
        self.assertIn("interrupted before the first frame; nothing written", stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "stats.csv")))

    def test_corrupt_first_frames_are_waited_out(self):
        out = self.out()
        result = run_fake(fake_args(frames=20, formats="MJPG", extra=["--corrupt-frame", "0"]),
                          track_args(out))
        self.assertCameraError(result, EXIT_STOPPED)
        stats = self.assertCompleteOutputs(out)
        # A readable frame initialises (the next, unless a busy machine dropped it).
        self.assertGreaterEqual(int(stats.frames[0]), 1)

    def assertRefusedToOpen(self, fake_extra, *fragments, track_extra=()):
        out = self.out()
        result = run_fake(fake_args(frames=5, extra=fake_extra), track_args(out, *track_extra))
        self.assertCameraError(result, 1, *fragments)
        self.assertEqual(result.stderr.count("\n"), 1, result.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "stats.csv")), "outputs started")

    def test_missing_device(self):
        self.assertRefusedToOpen(["--path", "/dev/video7"], f"{DEVICE}: no such device")

    def test_busy_device(self):
        self.assertRefusedToOpen(["--busy"], f"{DEVICE}: busy (another program uses it)")

    def test_not_a_capture_device(self):
        self.assertRefusedToOpen(["--not-capture"], f"{DEVICE}: not a video capture device")

    def test_format_the_camera_cannot_deliver(self):
        self.assertRefusedToOpen(["--formats", "RGB3,H264"],
                                 f"{DEVICE}: delivers none of GREY, YUYV, MJPG (it offers: "
                                 "RGB3, H264)")
        self.assertRefusedToOpen(["--formats", "YUYV", "--refuse", "YUYV"],
                                 f"{DEVICE}: delivers none of GREY, YUYV, MJPG")

    def test_half_size_camera_uses_the_calibration_scaled(self):
        out = self.out()
        # init.yaml's pixels at half size (pixel centres at integer coordinates).
        init = re.sub(r"^(\s*[uv]: )(\S+)$",
                      lambda m: f"{m.group(1)}{(float(m.group(2)) + 0.5) * 0.5 - 0.5!r}",
                      read_text(os.path.join(SEQ, "init.yaml")), flags=re.MULTILINE)
        init_path = self.write("init_half.yaml", init)
        args = track_args(out)
        args[args.index("--init") + 1] = init_path
        args.remove("--quiet")
        result = run_fake(fake_args(frames=60, extra=["--scale", "0.5"]), args)
        self.assertCameraError(result, EXIT_STOPPED)
        self.assertIn("is calibrated for 640x480: scaled to the camera's 320x240", result.stderr)
        self.assertLiveStats(self.assertCompleteOutputs(out))
        # Half the pixels: within a few millimetres still.
        live, _ = evaluate(out, "--first", "60", "--max-lost", "0", "--max-mean", "all=3")
        self.assertEqual(live.returncode, 0, output(live))

    def test_size_of_another_aspect_ratio(self):
        out = self.out()
        result = run_fake([FAKE, "--size", "320x200"], track_args(out))
        self.assertCameraError(result, 1, f"{DEVICE}: delivers 320x200, but",
                               "is calibrated for 640x480, another aspect ratio")
        self.assertFalse(os.path.exists(os.path.join(out, "stats.csv")))

    def test_real_missing_device_names_it(self):
        result = subprocess.run([TRACK, "/dev/video97", "-o",
                                 self.out(), "--camera", os.path.join(SEQ, "camera.yaml"),
                                 "--model", os.path.join(SEQ, "model.yaml"),
                                 "--init", os.path.join(SEQ, "init.yaml")],
                                capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertCameraError(result, 1, "/dev/video97: no such device")

    # ---- listing and windows -------------------------------------------------

    def test_list_cameras(self):
        result = run_fake([FAKE, "--formats", "YUYV,MJPG"], ["--list-cameras"])
        self.assertEqual(result.returncode, 0, output(result))
        self.assertEqual(result.stdout,
                         f"{DEVICE}: Fake Camera; YUYV 640x480@30fps; MJPG 640x480@30fps\n")
        none = run_fake([FAKE, "--no-cameras"], ["--list-cameras"])
        self.assertEqual(none.returncode, 1, output(none))
        self.assertEqual(none.stderr, "mimic-track: no cameras found (no /dev/video* device)\n")

    def test_list_cameras_on_this_machine(self):
        result = subprocess.run([TRACK, "--list-cameras"], capture_output=True, text=True,
                                timeout=TIMEOUT_S)
        if glob.glob("/dev/video[0-9]*"):
            self.assertEqual(result.returncode, 0, output(result))
            self.assertTrue(result.stdout.startswith("/dev/video"), output(result))
        else:
            self.assertEqual(result.returncode, 1, output(result))
            self.assertIn("no cameras found", result.stderr)

    def test_windows_need_a_display(self):
        for env_display in ({}, {"DISPLAY": ":97"}):
            env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
            env.update(env_display)
            for option in ("--show", "--init-click"):
                with self.subTest(option=option, display=env_display):
                    start = time.monotonic()
                    result = subprocess.run([*fake_args(frames=5), "--",
                                             *track_args(self.out(), option)],
                                            capture_output=True, text=True, timeout=30, env=env)
                    self.assertLess(time.monotonic() - start, 10)
                    self.assertCameraError(result, 1, f"{option} needs a window, but no display "
                                           "is available")

    # ---- a real camera ------------------------------------------------------

    def test_real_camera_named_by_MIMIC_TEST_CAMERA(self):
        device = os.environ.get("MIMIC_TEST_CAMERA", "")
        if not device:
            print("\nMIMIC_TEST_CAMERA is not set: the real-camera test did not run "
                  "(MIMIC_TEST_CAMERA=/dev/video0 ctest -R live.cli runs it)", file=sys.stderr)
            return
        listed = subprocess.run([TRACK, "--list-cameras"], capture_output=True, text=True,
                                timeout=TIMEOUT_S)
        self.assertEqual(listed.returncode, 0, output(listed))
        self.assertIn(device + ": ", listed.stdout)
        out = self.out()
        # The seed's 640x480 calibration (scaled to the camera's size when its
        # aspect ratio is 4:3); --min-gradient 0 so that any scene gives the
        # model observation points.
        result = subprocess.run([TRACK, device, "-o", out,
                                 "--camera", os.path.join(SEQ, "camera.yaml"),
                                 "--model", os.path.join(SEQ, "model.yaml"),
                                 "--init", os.path.join(SEQ, "init.yaml"), "--min-gradient", "0",
                                 "--max-frames", "60", "--quiet"],
                                capture_output=True, text=True, timeout=TIMEOUT_S)
        # The scene is not the model's arm: what matters is that frames arrive
        # in order with their timing, whatever the tracker makes of them.
        self.assertEqual(result.returncode, 0, output(result))
        stats = self.assertCompleteOutputs(out)
        self.assertEqual(len(stats), 60)
        self.assertLiveStats(stats)
        print(f"\nreal camera {device}: 60 frames, {int(stats['dropped'].sum())} dropped, "
              f"latency median {np.median(stats['latency_ms']):.1f} ms", file=sys.stderr)


def main():
    global FAKE, TRACK, SEQ, FILES_TRACK, EVALUATE, WORK
    parser = argparse.ArgumentParser(description="mimic-track on a live (fake or real) camera.",
                                     epilog="Further arguments go to unittest.")
    parser.add_argument("--fake", required=True, help="the fake_camera_track binary")
    parser.add_argument("--track", required=True, help="the mimic-track binary")
    parser.add_argument("--sequence", required=True, help="the generated seed_arm sequence")
    parser.add_argument("--files-track", required=True,
                        help="mimic-track's output on the sequence's files")
    parser.add_argument("--evaluate", required=True, help="python/evaluate.py")
    parser.add_argument("--tmp", required=True, help="where to write test files")
    args, rest = parser.parse_known_args()
    FAKE, TRACK = os.path.abspath(args.fake), os.path.abspath(args.track)
    SEQ, FILES_TRACK = os.path.abspath(args.sequence), os.path.abspath(args.files_track)
    EVALUATE = os.path.abspath(args.evaluate)
    for option, path in (("--fake", FAKE), ("--track", TRACK)):
        if not os.access(path, os.X_OK):
            parser.error(f"{option} {path}: not an executable")
    if not os.path.isfile(os.path.join(SEQ, "camera.yaml")):
        parser.error(f"--sequence {args.sequence}: not a sequence folder")
    WORK = cli_testing.make_work_dir(args.tmp)
    return cli_testing.run_unittests(WORK, rest)


if __name__ == "__main__":
    sys.exit(main())
