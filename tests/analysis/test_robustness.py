"""Tests of mimic_analysis/robustness.py's scoring on a hand-made fixture whose
figures are known exactly: 2 joints x 6 frames, the wrist moving 3, 4, 0, 5
and 12 px per frame; the tracker exact at first, then off by 10, 30, 60 and
70 mm at the wrist, frame 4 reported lost and frame 5 reported ok while 70 mm
off; 10 ms per tracked frame. With sigma columns (run_dirs_with_sigma): the
elbow's sigma 2, 6, 2 mm (z unknown at frame 2), the wrist's 20, 1, 1 mm."""

import os

import numpy as np
import pytest

from harness import write_text
from mimic_analysis import robustness

WRIST_UV = [(100, 100), (103, 100), (103, 104), (103, 104), (106, 108), (118, 108)]
WRIST_OFF_MM = [0, 0, 10, 30, 60, 70]
STATUS = ["ok", "ok", "ok", "ok", "lost", "ok"]


def _write_run_dirs(tmp_path, with_sigma):
    truth, track = tmp_path / "seq", tmp_path / "track"
    os.makedirs(truth / "ground_truth")
    os.makedirs(track)
    truth_rows, track_rows = ["frame,joint,x,y,z,u,v"], ["frame,joint,x,y,z,u,v"]
    if with_sigma:
        track_rows = ["frame,joint,x,y,z,u,v,sigma_x,sigma_y,sigma_z,sigma_px"]
    for k, ((u, v), off) in enumerate(zip(WRIST_UV, WRIST_OFF_MM)):
        truth_rows.append(f"{k},elbow,0,0,1,50,50")
        truth_rows.append(f"{k},wrist,0.1,0,1,{u},{v}")
        elbow_sigma = f",0.002,0.006,{'nan' if k == 2 else 0.002},1.5" if with_sigma else ""
        wrist_sigma = ",0.02,0.001,0.001,nan" if with_sigma else ""
        track_rows.append(f"{k},elbow,0,0.005,1,50,50{elbow_sigma}")  # 5 mm off throughout
        track_rows.append(f"{k},wrist,{0.1 + off / 1000},0,1,{u},{v}{wrist_sigma}")
    write_text(truth / "ground_truth" / "joints.csv", "\n".join(truth_rows) + "\n")
    write_text(track / "joints.csv", "\n".join(track_rows) + "\n")
    header = ("frame,status,timestamp,ms,ms_pyramid,ms_visibility,ms_solve,iterations,points,"
              "residual_rms,capture_time,latency_ms,dropped,message")
    stats = [header] + [f"{k},{s},{k / 30},{500 if k == 0 else 10},0,0,0,1,100,0,0,0,0,"
                        for k, s in enumerate(STATUS)]
    write_text(track / "stats.csv", "\n".join(stats) + "\n")
    return str(track), str(truth)


@pytest.fixture
def run_dirs(tmp_path):
    return _write_run_dirs(tmp_path, with_sigma=False)


@pytest.fixture
def run_dirs_with_sigma(tmp_path):
    return _write_run_dirs(tmp_path, with_sigma=True)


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
    # lost 1, partial 0, recovered 0, missed 1, one off-track run still
    # pending at the end (3 calm frames left): no recovery figure.
    assert "| 5.0 / 5.0 |" in row and "| 3 of 6 | 3 | 1 | 0 | 0 | 1 | 1 | - | 100 |" in row


@pytest.mark.parametrize("on_track, steps, runs, worst", [
    # Off at frames 2-4, calm from frame 3 (the step into it is 4 px): back at 5, 2 frames.
    ([1, 1, 0, 0, 0, 1], [1, 30, 4, 4, 4], 1, 2),
    # Off while still fast: recovery counts from the first calm frame only.
    ([1, 0, 0, 0, 1, 1], [30, 30, 30, 2, 2], 1, 0),
    # Two runs: the worst is kept.
    ([1, 0, 1, 0, 0, 0, 1], [1, 1, 1, 1, 1, 1], 2, 3),
    # Never back, with more than RECOVERY_FRAMES calm frames left: never.
    ([1] + [0] * 20, [1] * 20, 1, np.inf),
    # Never off.
    ([1, 1, 1], [1, 1], 0, np.nan),
])
def test_recovery_after_going_off_track(on_track, steps, runs, worst):
    got_runs, got_worst = robustness._recovery(np.array(on_track, dtype=bool), np.array(steps, float))
    assert got_runs == runs
    assert (np.isnan(got_worst) and np.isnan(worst)) or got_worst == worst


def test_a_track_without_sigma_has_no_uncertainty_figures(run_dirs):
    s = robustness.score("fixture", *run_dirs)
    assert s.sigma_samples == 0
    assert np.isnan(s.within_sigma_all) and np.isnan(s.median_sigma_mm)
    head, rule, row = robustness.uncertainty_markdown([s]).splitlines()
    assert row == "| fixture | 0 | - | - | - | - | - | - |"


def test_errors_within_one_sigma(run_dirs_with_sigma):
    s = robustness.score("fixture", *run_dirs_with_sigma)
    # Frames 1, 2, 3 and 5 (ok after frame 0; 4 was lost), 2 joints, 3 axes,
    # less the elbow's unknown sigma_z of frame 2.
    assert s.sigma_samples == 23
    # x: the elbow always (0 mm within 2), the wrist at frames 1 and 2 (0 and
    # 10 mm within 20; 30 and 70 are not); y: the elbow's 5 mm within 6.
    assert s.within_sigma == pytest.approx((6 / 8, 1.0, 1.0))
    assert s.within_sigma_all == pytest.approx(21 / 23)
    assert s.median_sigma_mm == pytest.approx(2.0)
    assert s.median_error_mm == pytest.approx(0.0)
    # Everything else is as without the columns.
    assert s.good_frames == 3 and s.missed == 1


def test_errors_past_sigma_are_counted_out(run_dirs_with_sigma):
    # A sigma of 4 mm at the elbow's y: its 5 mm error no longer within.
    track, truth = run_dirs_with_sigma
    path = os.path.join(track, "joints.csv")
    with open(path, encoding="utf-8") as stream:
        text = stream.read().replace(",0.002,0.006,", ",0.002,0.004,")
    write_text(path, text)
    s = robustness.score("fixture", track, truth)
    assert s.within_sigma == pytest.approx((6 / 8, 4 / 8, 1.0))
    assert s.within_sigma_all == pytest.approx(17 / 23)


def test_the_uncertainty_table(run_dirs_with_sigma):
    table = robustness.uncertainty_markdown([robustness.score("fixture", *run_dirs_with_sigma)])
    head, rule, row = table.splitlines()
    assert head.count("|") == rule.count("|") == row.count("|")
    assert row == "| fixture | 23 | 75 % | 100 % | 100 % | 91 % | 2.00 | 0.00 |"


def test_track_args_reach_every_tracker_run(run_dirs, tmp_path):
    # Stand-ins for the two programs: mimic-synth writes the fixture's truth,
    # mimic-track the fixture's track and the arguments it was given.
    track, truth = run_dirs
    bin_dir = tmp_path / "bin"
    os.makedirs(bin_dir)
    write_text(bin_dir / "mimic-synth", f'#!/bin/sh\nmkdir -p "$3" && cp -r {truth}/. "$3"\n')
    write_text(bin_dir / "mimic-track",
               f'#!/bin/sh\nmkdir -p "$3" && cp -r {track}/. "$3" && '
               f'echo "$@" >> {tmp_path}/track_args\n')
    for name in ("mimic-synth", "mimic-track"):
        os.chmod(bin_dir / name, 0o755)
    scenarios = [str(tmp_path / f"real_{n}.yaml") for n in ("a", "b")]
    assert robustness.main([*scenarios, "--bin", str(bin_dir), "--work", str(tmp_path / "work"),
                            "--track-arg=--solve", "--track-arg=decomposed"]) == 0
    runs = (tmp_path / "track_args").read_text().splitlines()
    assert len(runs) == 2
    assert all(run.endswith("--quiet --solve decomposed") for run in runs)
