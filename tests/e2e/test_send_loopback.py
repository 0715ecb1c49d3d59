"""Loopback test of the command stream: mimic-track --send on a sequence, a
UDP receiver on 127.0.0.1 (this test, or mimic-robot). Every frame's command
must arrive, in order, as one parseable JSON line; a frame that is lost or
skipped must hold the last good command, never send a new posture.
"""

import json
import os
import shutil
import socket
import subprocess
from typing import List, NamedTuple

import cv2
import numpy as np
import pytest

from harness import assert_usage_error, case, output, run
from mimic_analysis import csv_files
from mimic_analysis.png import png_size

FRAMES = 60  # of the generated seed_arm sequence, copied
LOST_FRAME, SKIPPED_FRAME = FRAMES // 2, FRAMES // 2 + 5
TIMEOUT_S = 300


class Sent(NamedTuple):
    commands: List[dict]  # the datagrams, parsed, in the order they arrived
    malformed: List[int]  # indices of datagrams that were not one JSON line
    out: str  # mimic-track's output folder
    sequence: str  # the altered copy it tracked


@pytest.fixture(scope="module")
def urdf(data_dir):
    return os.path.join(data_dir, "robots", "mini_arm.urdf")


@pytest.fixture(scope="module")
def altered_sequence(seed_arm_sequence, tmp_path_factory):
    """A copy of the sequence's first frames with a textureless frame (lost)
    and an undecodable one (skipped) in the middle."""
    seq = os.path.join(tmp_path_factory.mktemp("loopback"), "sequence")
    os.makedirs(os.path.join(seq, "frames"))
    for name in ("camera.yaml", "model.yaml", "init.yaml"):
        shutil.copy(os.path.join(seed_arm_sequence, name), seq)
    for k in range(FRAMES):
        shutil.copy(os.path.join(seed_arm_sequence, "frames", f"{k:06d}.png"),
                    os.path.join(seq, "frames", f"{k:06d}.png"))
    width, height = png_size(os.path.join(seq, "frames", "000000.png"))
    # Constant grey: no texture, so tracking cannot hold on it.
    assert cv2.imwrite(os.path.join(seq, "frames", f"{LOST_FRAME:06d}.png"),
                       np.full((height, width), 128, np.uint8))
    with open(os.path.join(seq, "frames", f"{SKIPPED_FRAME:06d}.png"), "wb") as stream:
        stream.write(b"not a png")
    return seq


@pytest.fixture(scope="module")
def sent(mimic_track, urdf, altered_sequence):
    """mimic-track --send to a UDP socket of this process, and what arrived."""
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    receiver.bind(("127.0.0.1", 0))
    port = receiver.getsockname()[1]
    out = os.path.join(os.path.dirname(altered_sequence), "track")
    with receiver:
        result = run(mimic_track, altered_sequence, "-o", out, "--quiet", "--robot", urdf,
                     "--send", f"udp://127.0.0.1:{port}", timeout=TIMEOUT_S)
        assert result.returncode == 0, f"mimic-track exited {result.returncode}{output(result)}"
        receiver.settimeout(2.0)
        commands, malformed = [], []
        try:
            while True:
                data = receiver.recv(65536)
                if not data.endswith(b"\n") or data.count(b"\n") != 1:
                    malformed.append(len(commands))
                commands.append(json.loads(data))
        except socket.timeout:
            pass
    return Sent(commands, malformed, out, altered_sequence)


def test_every_frame_sends_one_json_line_in_order(sent):
    assert sent.malformed == [], "datagrams that are not one JSON line"
    assert len(sent.commands) == FRAMES, \
        f"{len(sent.commands)} commands arrived for {FRAMES} frames"
    for i, command in enumerate(sent.commands):
        assert command["seq"] == i, f"command {i} has seq {command['seq']}: out of order or missing"


def test_lost_and_skipped_frames_hold_the_last_good_command(sent):
    stats = csv_files.read_stats(os.path.join(sent.out, "stats.csv"))
    statuses = dict(zip(stats.frames.tolist(), stats["status"]))
    assert statuses.get(LOST_FRAME) == "lost", f"frame {LOST_FRAME} has no texture"
    assert statuses.get(SKIPPED_FRAME) == "skipped", f"frame {SKIPPED_FRAME} is undecodable"
    by_seq = {c["seq"]: c for c in sent.commands}
    last_good = None
    for k in range(FRAMES):
        command = by_seq.get(k)
        if command is None:
            continue
        assert command["status"] == statuses.get(k), f"command {k}: stats.csv differs"
        if command["status"] in ("ok", "recovered"):
            assert not command["held"], f"command {k}: {command['status']} but held"
            last_good = command["joints"]
        else:
            assert command["held"], f"command {k}: {command['status']} but not held"
            if last_good is not None:
                assert command["joints"] == last_good, \
                    f"command {k}: {command['status']} sent other joints than the last good command"


def test_what_was_sent_is_what_robot_joints_csv_records(sent):
    robot = csv_files.read_robot_joints(os.path.join(sent.out, "robot_joints.csv"))
    frames = list(robot.frames)
    for command in sent.commands:
        k = command["seq"]
        recorded = {j: float(robot.angles[j][frames.index(k)]) for j in robot.angles}
        assert all(abs(recorded[j] - command["joints"].get(j, float("nan"))) <= 1e-6
                   for j in recorded), f"command {k}: joints differ from robot_joints.csv"


def test_mimic_robot_renders_the_recorded_stream(sent, mimic_robot, urdf):
    # The same stream, replayed from the CSV the run wrote.
    views = os.path.join(os.path.dirname(sent.out), "views") + "/"
    result = run(mimic_robot, "--robot", urdf, "--csv", os.path.join(sent.out, "robot_joints.csv"),
                 "-o", views, "--size", "160x120", timeout=TIMEOUT_S)
    rendered = sorted(os.listdir(views)) if os.path.isdir(views) else []
    assert result.returncode == 0 and len(rendered) == FRAMES, \
        f"mimic-robot: exit {result.returncode}, {len(rendered)} views{output(result)}"
    assert png_size(os.path.join(views, rendered[0])) == (320, 120)  # front and side


def test_mimic_robot_refuses_a_bad_command_line(mimic_robot, tmp_path):
    # Values are checked whole: "3x" and "640x480junk" are not numbers or sizes.
    csv = str(tmp_path / "robot_joints.csv")
    views = str(tmp_path / "views") + "/"
    cases = {
        "--max-frames 3x": (["--csv", csv, "-o", views, "--max-frames", "3x"], "--max-frames"),
        "--max-frames 0": (["--csv", csv, "-o", views, "--max-frames", "0"], "--max-frames"),
        "--size junk": (["--csv", csv, "-o", views, "--size", "640x480junk"], "--size"),
        "--size small": (["--csv", csv, "-o", views, "--size", "32x32"], "--size"),
        "--timeout 0": (["--listen", "udp://:9", "-o", views, "--timeout", "0"], "--timeout"),
        "both sources": (["--csv", csv, "--listen", "udp://:9", "-o", views], "--listen"),
        "no source": (["-o", views], "give either --listen or --csv"),
        "nothing to do": (["--csv", csv], "nothing to do"),
        "unknown option": (["--csv", csv, "-o", views, "--bogus"], "unknown option --bogus"),
        "stray argument": (["--csv", csv, "-o", views, "extra"], "unexpected argument extra"),
    }
    for name, (args, fragment) in cases.items():
        with case(name):
            assert_usage_error(run(mimic_robot, *args, timeout=60), "mimic-robot", fragment)
            assert not os.path.exists(views)


def test_mimic_robot_listening_renders_every_command(sent, mimic_track, mimic_robot, urdf):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    listen_port = probe.getsockname()[1]
    probe.close()
    work = os.path.dirname(sent.out)
    live_views = os.path.join(work, "live_views") + "/"
    robot = subprocess.Popen([mimic_robot, "--robot", urdf, "--listen",
                              f"udp://127.0.0.1:{listen_port}", "-o", live_views, "--size",
                              "160x120", "--timeout", "3"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        # Sent once it listens (it says so on stderr).
        ready = robot.stderr.readline()
        assert "listening" in ready, f"mimic-robot --listen did not start: {ready.strip()}"
        live_frames = 20
        result = run(mimic_track, sent.sequence, "-o", os.path.join(work, "track_live"), "--quiet",
                     "--robot", urdf, "--send", f"udp://127.0.0.1:{listen_port}",
                     "--max-frames", live_frames, timeout=TIMEOUT_S)
        code = robot.wait(timeout=60)
        shown = sorted(os.listdir(live_views)) if os.path.isdir(live_views) else []
        assert (result.returncode, code, len(shown)) == (0, 0, live_frames), \
            f"mimic-robot --listen: exit {code}, {len(shown)} views of {live_frames}"
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
