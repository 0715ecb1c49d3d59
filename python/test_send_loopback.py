#!/usr/bin/python3
"""Loopback test of the command stream: mimic-track --send on a sequence, a
UDP receiver on 127.0.0.1 (this script, or mimic-robot). Every frame's
command must arrive, in order, as one parseable JSON line; a frame that is
lost or skipped must hold the last good command, never send a new posture.

  test_send_loopback.py --track build/bin/mimic-track --robot-bin build/bin/mimic-robot \\
      --sequence build/sequences/seed_arm --urdf data/robots/mini_arm.urdf --tmp /tmp/loop
"""

import argparse
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mimic_csv  # noqa: E402


def grey_png(path, width, height, value=128):
    """A constant grey 8-bit PNG: no texture, so tracking cannot hold on it."""
    raw = b"".join(b"\x00" + bytes([value]) * width for _ in range(height))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    with open(path, "wb") as out:
        out.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
                  + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    return struct.unpack(">II", head[16:24])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--track", required=True)
    parser.add_argument("--robot-bin", required=True, help="mimic-robot, to check it renders the stream")
    parser.add_argument("--sequence", required=True, help="a generated sequence folder")
    parser.add_argument("--urdf", required=True)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--tmp", required=True)
    args = parser.parse_args()
    failures = []

    # A copy of the sequence's first frames with a textureless frame (lost)
    # and an undecodable one (skipped) in the middle.
    seq = os.path.join(args.tmp, "sequence")
    shutil.rmtree(args.tmp, ignore_errors=True)
    os.makedirs(os.path.join(seq, "frames"))
    for name in ("camera.yaml", "model.yaml", "init.yaml"):
        shutil.copy(os.path.join(args.sequence, name), seq)
    for k in range(args.frames):
        shutil.copy(os.path.join(args.sequence, "frames", f"{k:06d}.png"),
                    os.path.join(seq, "frames", f"{k:06d}.png"))
    width, height = png_size(os.path.join(seq, "frames", "000000.png"))
    lost_frame, skipped_frame = args.frames // 2, args.frames // 2 + 5
    grey_png(os.path.join(seq, "frames", f"{lost_frame:06d}.png"), width, height)
    with open(os.path.join(seq, "frames", f"{skipped_frame:06d}.png"), "wb") as f:
        f.write(b"not a png")

    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    receiver.bind(("127.0.0.1", 0))
    port = receiver.getsockname()[1]
    out = os.path.join(args.tmp, "track")
    run = subprocess.run([args.track, seq, "-o", out, "--quiet", "--robot", args.urdf,
                          "--send", f"udp://127.0.0.1:{port}"], capture_output=True, text=True,
                         timeout=300)
    if run.returncode != 0:
        print(f"FAIL mimic-track exited {run.returncode}: {run.stderr.strip()}")
        return 1

    receiver.settimeout(2.0)
    commands = []
    try:
        while True:
            data = receiver.recv(65536)
            if not data.endswith(b"\n") or data.count(b"\n") != 1:
                failures.append(f"datagram {len(commands)} is not one JSON line")
            commands.append(json.loads(data))
    except socket.timeout:
        pass
    stats = mimic_csv.read_stats(os.path.join(out, "stats.csv"))
    robot = mimic_csv.read_robot_joints(os.path.join(out, "robot_joints.csv"))
    if len(commands) != args.frames:
        failures.append(f"{len(commands)} commands arrived for {args.frames} frames")
    for i, c in enumerate(commands):
        if c["seq"] != i:
            failures.append(f"command {i} has seq {c['seq']}: out of order or missing")
            break
    by_seq = {c["seq"]: c for c in commands}
    statuses = dict(zip(stats.frames.tolist(), stats["status"]))
    if statuses.get(lost_frame) != "lost":
        failures.append(f"frame {lost_frame} (no texture) is {statuses.get(lost_frame)}, not lost")
    if statuses.get(skipped_frame) != "skipped":
        failures.append(f"frame {skipped_frame} (undecodable) is {statuses.get(skipped_frame)}")
    last_good = None
    for k in range(args.frames):
        c = by_seq.get(k)
        if c is None:
            continue
        if c["status"] != statuses.get(k):
            failures.append(f"command {k}: status {c['status']}, stats.csv says {statuses.get(k)}")
        if c["status"] == "ok":
            if c["held"]:
                failures.append(f"command {k}: ok but held")
            last_good = c["joints"]
        else:
            if not c["held"]:
                failures.append(f"command {k}: {c['status']} but not held")
            if last_good is not None and c["joints"] != last_good:
                failures.append(f"command {k}: {c['status']} sent other joints than the last good command")
        # What was sent is what robot_joints.csv records.
        recorded = {j: float(robot.angles[j][list(robot.frames).index(k)]) for j in robot.angles}
        if any(abs(recorded[j] - c["joints"].get(j, float("nan"))) > 1e-6 for j in recorded):
            failures.append(f"command {k}: joints differ from robot_joints.csv")

    # mimic-robot renders the same stream (replayed from the CSV the run wrote).
    views = os.path.join(args.tmp, "views") + "/"
    run = subprocess.run([args.robot_bin, "--robot", args.urdf, "--csv",
                          os.path.join(out, "robot_joints.csv"), "-o", views, "--size", "160x120"],
                         capture_output=True, text=True, timeout=300)
    rendered = sorted(os.listdir(views)) if os.path.isdir(views) else []
    if run.returncode != 0 or len(rendered) != args.frames:
        failures.append(f"mimic-robot: exit {run.returncode}, {len(rendered)} views: {run.stderr.strip()}")
    elif png_size(os.path.join(views, rendered[0])) != (320, 120):
        failures.append(f"mimic-robot view size {png_size(os.path.join(views, rendered[0]))}")

    # mimic-robot listening on the stream itself renders every command.
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    listen_port = probe.getsockname()[1]
    probe.close()
    live_views = os.path.join(args.tmp, "live_views") + "/"
    robot = subprocess.Popen([args.robot_bin, "--robot", args.urdf, "--listen",
                              f"udp://127.0.0.1:{listen_port}", "-o", live_views, "--size", "160x120",
                              "--timeout", "3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Wait until it listens (it says so on stderr) before sending.
        ready = robot.stderr.readline()
        if "listening" not in ready:
            failures.append(f"mimic-robot --listen did not start: {ready.strip()}")
        live_frames = 20
        run = subprocess.run([args.track, seq, "-o", os.path.join(args.tmp, "track_live"), "--quiet",
                              "--robot", args.urdf, "--send", f"udp://127.0.0.1:{listen_port}",
                              "--max-frames", str(live_frames)], capture_output=True, text=True,
                             timeout=300)
        code = robot.wait(timeout=60)
        shown = sorted(os.listdir(live_views)) if os.path.isdir(live_views) else []
        if run.returncode != 0 or code != 0 or len(shown) != live_frames:
            failures.append(f"mimic-robot --listen: exit {code}, {len(shown)} views of {live_frames}")
    finally:
        if robot.poll() is None:
            robot.kill()

    for f in failures:
        print("FAIL", f)
    print(f"{len(commands)} commands received; {0 if failures else 1} passed, "
          f"{1 if failures else 0} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
