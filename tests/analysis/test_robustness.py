"""Tests of mimic_analysis/robustness.py's scoring on a hand-made fixture whose
figures are known exactly: 2 joints x 6 frames, the wrist moving 3, 4, 0, 5
and 12 px per frame; the tracker exact at first, then off by 10, 30, 60 and
70 mm at the wrist, frame 4 reported lost and frame 5 reported ok while 70 mm
off; 10 ms per tracked frame."""

import os

import numpy as np
import pytest

from harness import write_text
from mimic_analysis import robustness

WRIST_UV = [(100, 100), (103, 100), (103, 104), (103, 104), (106, 108), (118, 108)]
WRIST_OFF_MM = [0, 0, 10, 30, 60, 70]
STATUS = ["ok", "ok", "ok", "ok", "lost", "ok"]


@pytest.fixture
def run_dirs(tmp_path):
    truth, track = tmp_path / "seq", tmp_path / "track"
    os.makedirs(truth / "ground_truth")
    os.makedirs(track)
    truth_rows, track_rows = ["frame,joint,x,y,z,u,v"], ["frame,joint,x,y,z,u,v"]
    for k, ((u, v), off) in enumerate(zip(WRIST_UV, WRIST_OFF_MM)):
        truth_rows.append(f"{k},elbow,0,0,1,50,50")
        truth_rows.append(f"{k},wrist,0.1,0,1,{u},{v}")
        track_rows.append(f"{k},elbow,0,0.005,1,50,50")  # 5 mm off throughout
        track_rows.append(f"{k},wrist,{0.1 + off / 1000},0,1,{u},{v}")
    write_text(truth / "ground_truth" / "joints.csv", "\n".join(truth_rows) + "\n")
    write_text(track / "joints.csv", "\n".join(track_rows) + "\n")
    header = ("frame,status,timestamp,ms,ms_pyramid,ms_visibility,ms_solve,iterations,points,"
              "residual_rms,capture_time,latency_ms,dropped,message")
    stats = [header] + [f"{k},{s},{k / 30},{500 if k == 0 else 10},0,0,0,1,100,0,0,0,0,"
                        for k, s in enumerate(STATUS)]
    write_text(track / "stats.csv", "\n".join(stats) + "\n")
    return str(track), str(truth)


def test_the_fixtures_figures(run_dirs):
    s = robustness.score("fixture", *run_dirs)
    assert s.frames == 6
    steps = [3, 4, 0, 5, 12]
    assert s.wrist_p95_px == pytest.approx(np.percentile(steps, 95))
    assert s.wrist_max_px == pytest.approx(12)
    assert s.mean_mm["elbow"] == pytest.approx(5)
    assert s.max_mm["elbow"] == pytest.approx(5)
    assert s.mean_mm["wrist"] == pytest.approx(np.mean(WRIST_OFF_MM))
    assert s.max_mm["wrist"] == pytest.approx(70)
    assert s.good_frames == 3  # frames 0, 1, 2 (10 mm)
    assert s.first_bad == 3
    assert s.lost == 1
    assert s.missed == 1  # frame 5: ok at 70 mm; frame 4 was reported lost
    assert s.fps == pytest.approx(100)  # 10 ms per tracked frame, initialisation left out


def test_a_frame_the_tracker_never_wrote_counts_as_off(run_dirs):
    track, truth = run_dirs
    path = os.path.join(track, "joints.csv")
    with open(path, encoding="utf-8") as stream:
        lines = [line for line in stream if not line.startswith("1,")]
    write_text(path, "".join(lines))
    s = robustness.score("fixture", track, truth)
    assert s.good_frames == 2
    assert s.first_bad == 1


def test_the_markdown_table(run_dirs):
    table = robustness.markdown([robustness.score("fixture", *run_dirs)])
    head, rule, row = table.splitlines()
    assert head.count("|") == rule.count("|") == row.count("|")
    assert row.startswith("| fixture | 6 | ")
    assert "| 5.0 / 5.0 |" in row and "| 3 of 6 | 3 | 1 | 1 | 100 |" in row
