"""Fault runs: what mimic-track does when the world around it fails mid-run.

- The camera (the fake V4L2 camera of tests/fake_camera_track.cc) vanishes: one line
  naming the device, exit 4, every output file complete up to the last finished frame;
  when it comes back, the same command tracks again into the same folder. A camera that
  pauses for less than --camera-timeout and delivers again: tracking goes on, the gap
  counted as dropped.
- The command receiver is not there, or goes away midway (--send udp://...): tracking
  goes on over every frame, and the failed sends are counted and reported.
- The disk fills (a file-size limit, RLIMIT_FSIZE as `ulimit -f` sets it, stands in):
  one line naming the file that could not be written and the last frame the output
  holds, exit 1, and every CSV file complete, all ending at that frame. An overlay video
  cut short is named with the frames it holds. mimic-synth: one line naming the file,
  exit 1, no unfinished folder left (a sequence it would replace kept); mimic-robot: one
  line naming its video (and the frames it holds) or the image, exit 1.
"""

import math
import os
import re
import resource
import socket
import subprocess
import threading

import pytest

from harness import assert_complete_csvs, output, read_text, run
from mimic_analysis import csv_files

TIMEOUT_S = 120
DEVICE = "/dev/video0"  # the fake's path
OUTPUTS = ("joints.csv", "motion.csv", "poses.csv", "stats.csv")
ROBOT_OUTPUTS = OUTPUTS + ("robot_joints.csv",)
ERROR_PREFIX = "mimic-track: error: "
EXIT_BAD, EXIT_STOPPED, EXIT_DISCONNECTED = 1, 3, 4


@pytest.fixture
def given(fake_camera_track, mimic_track, seed_arm_sequence, data_dir, tmp_path):
    class Given:
        fake, track, seq, tmp = fake_camera_track, mimic_track, seed_arm_sequence, str(tmp_path)
        urdf = os.path.join(data_dir, "robots", "mini_arm.urdf")

        def camera_args(self, out, *extra, timeout=0.5):
            """mimic-track's arguments for the fake camera playing seed_arm."""
            seq = self.seq
            return [DEVICE, "-o", out, "--camera", os.path.join(seq, "camera.yaml"),
                    "--model", os.path.join(seq, "model.yaml"),
                    "--init", os.path.join(seq, "init.yaml"),
                    "--camera-timeout", str(timeout), "--quiet", *extra]

        def run_fake(self, fake_extra, track_args):
            return run(self.fake, "--frames", self.seq, "--fps", "30", "--formats", "YUYV",
                       *fake_extra, "--", *track_args, timeout=TIMEOUT_S)

    return Given()


def error_lines(result):
    return [line for line in result.stderr.splitlines() if line.startswith(ERROR_PREFIX)]


def assert_complete(out, names=OUTPUTS):
    """Every file complete (no partial line, every joint or link in every frame), all
    holding the same frames; returns those frames."""
    frames = assert_complete_csvs(out, names)
    for name in names:
        assert frames[name] == frames["stats.csv"], name
    return frames["stats.csv"]


# ---- the camera ---------------------------------------------------------------

def test_camera_vanishing_then_coming_back(given):
    out = os.path.join(given.tmp, "out")
    result = given.run_fake(["--first", "60", "--vanish-after", "30"],
                            given.camera_args(out, "--robot", given.urdf))
    assert result.returncode == EXIT_DISCONNECTED, output(result)
    assert error_lines(result) == [f"{ERROR_PREFIX}{DEVICE}: disconnected"], result.stderr
    frames = assert_complete(out, ROBOT_OUTPUTS)  # a live run may drop a frame or two
    assert (frames[0], frames[-1]) == (0, 29), frames

    # Plugged in again: the same command starts afresh in the same folder (nothing left of
    # the first run), and ends as this camera does, going quiet after its 40 frames.
    result = given.run_fake(["--first", "40", "--stop-after", "40"],
                            given.camera_args(out, "--robot", given.urdf))
    assert result.returncode == EXIT_STOPPED, output(result)
    assert len(error_lines(result)) == 1 and "camera stopped delivering" in result.stderr
    frames = assert_complete(out, ROBOT_OUTPUTS)
    assert (frames[0], frames[-1]) == (0, 39), frames


def test_camera_pausing_within_its_timeout_goes_on(given):
    # 15 frame periods (0.5 s) of silence, the timeout 1.5 s: not a fault.
    out = os.path.join(given.tmp, "out")
    result = given.run_fake(["--first", "75", "--stop-after", "75", "--pause-after", "30",
                             "--pause-frames", "15"], given.camera_args(out, timeout=1.5))
    assert result.returncode == EXIT_STOPPED, output(result)  # at the end, not at the pause
    assert len(error_lines(result)) == 1, result.stderr
    assert "no frame for 1500 ms" in error_lines(result)[0]
    frames = assert_complete(out)
    assert frames[-1] == 74
    stats = csv_files.read_stats(os.path.join(out, "stats.csv"))
    dropped = dict(zip(stats.frames.tolist(), stats["dropped"].astype(int).tolist()))
    assert not set(range(30, 45)) & set(frames)  # never delivered
    after = min(k for k in frames if k >= 45)
    assert dropped[after] >= 15, dropped  # the gap, counted before the first frame after it
    assert sum(dropped.values()) + len(frames) == 75


# ---- the command receiver -----------------------------------------------------

FRAMES = 60  # of seed_arm, for the send tests


def free_udp_port():
    """A port nobody listens on (bound and released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def assert_send_failures_reported(result, port, frames):
    """The count of commands not sent, on stderr, naming the receiver (also with --quiet)."""
    match = re.search(rf"(\d+) of {frames} commands could not be sent to udp://127\.0\.0\.1:{port}",
                      result.stderr)
    assert match, result.stderr
    assert 0 < int(match[1]) <= frames


def track_sending(given, port, frames=FRAMES):
    out = os.path.join(given.tmp, "out")
    return out, subprocess.Popen(
        [given.track, given.seq, "-o", out, "--quiet", "--max-frames", str(frames), "--robot",
         given.urdf, "--send", f"udp://127.0.0.1:{port}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process):
    try:
        stdout, stderr = process.communicate(timeout=TIMEOUT_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


@pytest.fixture
def nobody_listening(given):
    port = free_udp_port()
    out, process = track_sending(given, port)
    return port, out, finish(process)


def test_nobody_listening_tracking_goes_on(nobody_listening):
    _, out, result = nobody_listening
    assert result.returncode == 0, output(result)
    assert error_lines(result) == [], result.stderr
    assert assert_complete(out, ROBOT_OUTPUTS) == list(range(FRAMES))


def test_nobody_listening_failed_sends_are_reported(nobody_listening):
    port, _, result = nobody_listening
    assert_send_failures_reported(result, port, FRAMES)


@pytest.fixture
def listener_gone_midway(given):
    """A receiver that takes 10 commands and closes; mimic-track tracking 200 frames."""
    frames = 200
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(TIMEOUT_S)
    port = receiver.getsockname()[1]
    received = []

    def receive():
        with receiver:
            while len(received) < 10:
                received.append(receiver.recv(65536))

    thread = threading.Thread(target=receive)
    thread.start()
    out, process = track_sending(given, port, frames)
    thread.join(TIMEOUT_S)
    still_running = process.poll() is None  # the receiver went away while it tracked
    return port, out, finish(process), received, still_running, frames


def test_listener_gone_midway_tracking_goes_on(listener_gone_midway):
    _, out, result, received, still_running, frames = listener_gone_midway
    assert len(received) == 10
    assert still_running, "mimic-track finished before the receiver closed: nothing tested"
    assert result.returncode == 0, output(result)
    assert error_lines(result) == [], result.stderr
    assert assert_complete(out, ROBOT_OUTPUTS) == list(range(frames))


def test_listener_gone_midway_failed_sends_are_reported(listener_gone_midway):
    port, _, result, _, _, frames = listener_gone_midway
    assert_send_failures_reported(result, port, frames)


# ---- a full disk ----------------------------------------------------------------

def limit_file_size(nbytes):
    """preexec_fn: the child may write no file beyond NBYTES (as `ulimit -f` does)."""
    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, resource.RLIM_INFINITY))
    return preexec


@pytest.mark.parametrize("limit_kb", [8, 40])
def test_full_disk_names_the_file_and_keeps_complete_files(given, limit_kb):
    out = os.path.join(given.tmp, "out")
    result = run(given.track, given.seq, "-o", out, "--quiet", "--robot", given.urdf,
                 preexec_fn=limit_file_size(limit_kb * 1024), timeout=TIMEOUT_S)
    assert result.returncode == EXIT_BAD, output(result)
    # One line: the file (joints.csv, the widest, fills first), why, and where the output ends.
    assert result.stderr.count("\n") == 1, result.stderr
    match = re.fullmatch(rf"{ERROR_PREFIX}{re.escape(out)}/joints\.csv: cannot be written "
                         r"\(File too large\); the output ends at frame (\d+)\n", result.stderr)
    assert match, result.stderr
    last = int(match[1])
    assert last > 0
    frames = assert_complete(out, OUTPUTS)
    assert frames == list(range(last + 1))
    # The robot's joints are written after the tracker's: the same frames.
    robot = assert_complete_csvs(out, ["robot_joints.csv"])["robot_joints.csv"]
    assert robot == frames
    assert os.path.getsize(os.path.join(out, "joints.csv")) <= limit_kb * 1024


def test_full_disk_before_the_first_row(given):
    out = os.path.join(given.tmp, "out")
    result = run(given.track, given.seq, "-o", out, "--quiet",
                 preexec_fn=limit_file_size(40), timeout=TIMEOUT_S)
    assert result.returncode == EXIT_BAD, output(result)
    assert result.stderr == (f"{ERROR_PREFIX}{out}/joints.csv: cannot be written "
                             "(File too large)\n"), result.stderr
    assert read_text(os.path.join(out, "joints.csv")) == ""


# ---- a full disk: mimic-track's overlay video, mimic-synth, mimic-robot -------

def test_full_disk_overlay_video_is_checked_and_named(given):
    """cv::VideoWriter reports no failed write: the video is checked when the run ends. The
    limit (per file) leaves room for every CSV row and for only part of the video."""
    out = os.path.join(given.tmp, "out")
    video = os.path.join(out, "overlay.avi")
    frames = 120
    result = run(given.track, given.seq, "-o", out, "--overlay", video, "--quiet",
                 "--max-frames", str(frames), preexec_fn=limit_file_size(1 << 20),
                 timeout=TIMEOUT_S)
    assert result.returncode == EXIT_BAD, output(result)
    match = re.fullmatch(rf"{ERROR_PREFIX}{re.escape(video)}: cannot be written in full: it holds "
                         rf"(\d+) of the {frames} frames written \(the disk is full, or a write "
                         r"failed\)\n", result.stderr)
    assert match, result.stderr
    held = int(match[1])
    assert 0 < held < frames
    assert os.path.getsize(video) <= 1 << 20
    # Every CSV file holds every frame.
    assert assert_complete(out) == list(range(frames))


def test_full_disk_csv_and_overlay_video_both_named(given):
    """A CSV file that cannot be written ends the run; the video, cut short before it, is
    named too, each in its own line."""
    out = os.path.join(given.tmp, "out")
    video = os.path.join(out, "overlay.avi")
    result = run(given.track, given.seq, "-o", out, "--overlay", video, "--quiet",
                 preexec_fn=limit_file_size(40 * 1024), timeout=TIMEOUT_S)
    assert result.returncode == EXIT_BAD, output(result)
    lines = result.stderr.splitlines()
    assert len(lines) == 2, result.stderr
    match = re.fullmatch(rf"{ERROR_PREFIX}{re.escape(out)}/joints\.csv: cannot be written "
                         r"\(File too large\); the output ends at frame (\d+)", lines[0])
    assert match, result.stderr
    last = int(match[1])
    assert re.fullmatch(rf"{ERROR_PREFIX}{re.escape(video)}: cannot be written in full: it holds "
                        rf"\d+ of the {last + 1} frames written .*", lines[1]), result.stderr
    assert assert_complete(out) == list(range(last + 1))


@pytest.fixture
def synth(mimic_synth, tmp_path):
    """Runs mimic-synth on seed_arm under a file-size limit (None: none)."""
    def synth(out, frames, limit=None):
        return run(mimic_synth, "seed_arm", "-o", out, "--frames", str(frames), "--quiet",
                   preexec_fn=limit_file_size(limit) if limit else None, timeout=TIMEOUT_S)
    return synth


def assert_nothing_left_over(out):
    parent, name = os.path.split(out)
    assert [f for f in os.listdir(parent) if f.startswith(name + ".")] == []


@pytest.mark.parametrize("what, frames, limit_kb, file_pattern", [
    # 200 frames of ground truth (about 40 kB in joints.csv) over 16 kB
    ("ground truth", 200, 16, r"ground_truth/joints\.csv"),
    # every CSV file fits, a frame (a PNG of about 530 kB) does not
    ("frames", 12, 300, r"frames/0000\d\d\.png"),
])
def test_full_disk_synth_names_the_file_and_leaves_no_partial_folder(synth, tmp_path, what, frames,
                                                                     limit_kb, file_pattern):
    out = os.path.join(str(tmp_path), "seq")
    result = synth(out, frames, limit_kb * 1024)
    assert result.returncode == 1, output(result)  # not killed by SIGXFSZ
    assert re.fullmatch(rf"mimic-synth: error: {re.escape(out)}/{file_pattern}: cannot be written "
                        r"\(File too large\); nothing written \(the unfinished folder is "
                        r"removed\)\n", result.stderr), result.stderr
    assert not os.path.exists(out)
    assert_nothing_left_over(out)


def test_full_disk_synth_keeps_the_sequence_it_would_replace(synth, tmp_path):
    out = os.path.join(str(tmp_path), "seq")
    assert synth(out, 3).returncode == 0
    before = sorted(os.listdir(os.path.join(out, "frames")))
    result = synth(out, 12, 300 * 1024)
    assert result.returncode == 1, output(result)
    assert sorted(os.listdir(os.path.join(out, "frames"))) == before == [
        "000000.png", "000001.png", "000002.png"]
    assert_complete_csvs(os.path.join(out, "ground_truth"), ["joints.csv", "poses.csv",
                                                              "motion.csv"])
    assert_nothing_left_over(out)


MINI_ARM_JOINTS = ("right/shoulder_roll", "right/shoulder_pitch", "right/shoulder_yaw",
                   "right/elbow", "right/wrist_roll", "right/wrist_pitch", "right/wrist_yaw")


@pytest.fixture
def robot_joints(tmp_path):
    """A robot_joints.csv of 60 postures of mini_arm."""
    path = os.path.join(str(tmp_path), "robot_joints.csv")
    with open(path, "w", encoding="utf-8") as stream:
        stream.write("frame,joint,angle\n")
        for k in range(60):
            for i, joint in enumerate(MINI_ARM_JOINTS):
                stream.write(f"{k},{joint},{0.5 * math.sin(k / 10 + i):.6f}\n")
    return path


def robot_under_limit(given, mimic_robot, robot_joints, out, limit):
    return run(mimic_robot, "--robot", given.urdf, "--csv", robot_joints, "-o", out,
               preexec_fn=limit_file_size(limit), timeout=TIMEOUT_S)


@pytest.mark.parametrize("name", ["robot.avi", "robot.mp4"])
def test_full_disk_robot_video_names_the_file_and_the_frames_it_holds(given, mimic_robot,
                                                                      robot_joints, name):
    video = os.path.join(given.tmp, name)
    result = robot_under_limit(given, mimic_robot, robot_joints, video, 300 * 1024)
    assert result.returncode == 1, output(result)  # not killed by SIGXFSZ
    match = re.fullmatch(rf"mimic-robot: error: {re.escape(video)}: cannot be written in full: it "
                         r"holds (\d+) of the 60 frames written \(the disk is full, or a write "
                         r"failed\)\n", result.stderr)
    assert match, result.stderr
    held = int(match[1])
    # MJPEG in AVI keeps the frames before the limit; an MP4 without its index (written
    # last) holds none.
    assert (0 < held < 60) if name.endswith(".avi") else held == 0, held


def test_full_disk_robot_folder_keeps_no_partial_image(given, mimic_robot, robot_joints):
    folder = os.path.join(given.tmp, "views") + "/"
    result = robot_under_limit(given, mimic_robot, robot_joints, folder, 10 * 1024)
    assert result.returncode == 1, output(result)
    assert result.stderr == (f"mimic-robot: error: {folder}000000.png: cannot be written (File "
                             "too large); the folder holds its first 0 frames\n"), result.stderr
    assert os.listdir(folder) == []
