"""Tests of mimic_analysis/evaluate.py (evaluate.py) on a hand-made fixture whose
figures are known exactly.

The fixture: 3 joints x 4 frames; the tracker's estimate is the truth plus
offsets chosen so that the error magnitudes are whole millimetres:
shoulder 1, 1, 1, 1; elbow 1, 2, 3, 4; wrist 5, 2, 7, 9 (3-D offsets such as
(3, 4, 0) mm). Each test writes its fixture into its own tmp_path.
"""

import contextlib
import io
import math
import os
import sys

import pytest

from harness import run, write_text
from mimic_analysis import csv_files, evaluate

JOINTS = ("shoulder", "elbow", "wrist")
# Truth positions (m) per frame and joint: an arm moving a little.
TRUTH = {
    "shoulder": [(-0.198, -0.267673469, 1.45), (-0.195644411, -0.266962278, 1.4510052),
                 (-0.19, -0.26, 1.452), (-0.187, -0.259, 1.4531)],
    "elbow": [(-0.0669883816, 0.0132819645, 1.44999999), (-0.068, 0.0155, 1.4536608),
              (-0.069, 0.016, 1.455), (-0.0703, 0.0171, 1.4572)],
    "wrist": [(0.171, 0.0921, 1.38), (0.1688, 0.0957, 1.3822), (0.1651, 0.0993, 1.3861),
              (0.1609, 0.1034, 1.3907)],
}
# Tracker minus truth (mm); the magnitudes are the comments.
OFFSETS_MM = {
    "shoulder": [(1, 0, 0), (0, -1, 0), (0, 0, 1), (-1, 0, 0)],  # 1 1 1 1
    "elbow": [(1, 0, 0), (0, 2, 0), (0, 0, -3), (4, 0, 0)],  # 1 2 3 4
    "wrist": [(3, 4, 0), (0, 0, -2), (2, -3, 6), (-1, 4, 8)],  # 5 2 7 9
}
# Worked by hand from the magnitudes e (mm): mean, population variance of
# e/10 (cm^2), max, sqrt(mean(e^2)); then from the offsets, mean |dz| (depth)
# and mean sqrt(dx^2 + dy^2) (across).
EXPECTED = {
    "shoulder": (4, 1.0, 0.0, 1.0, 1.0, 0.25, 0.75),  # depth 0 0 1 0, across 1 1 0 1
    "elbow": (4, 2.5, 0.0125, 4.0, math.sqrt(7.5),  # variance: (.15^2+.05^2)*2/4
              0.75, 1.75),  # depth 0 0 3 0, across 1 2 0 4
    "wrist": (4, 5.75, 0.066875, 9.0, math.sqrt(39.75),  # (.075^2+.375^2+.125^2+.325^2)/4
              4.0, (5 + math.sqrt(13) + math.sqrt(17)) / 4),  # depth 0 2 6 8, across 5 0 ...
}
# The same, in the printed precision, next to the seed's figures.
EXPECTED_TABLE = """\
joint     mean (mm)  variance (cm^2)  max (mm)  RMS (mm)  seed mean (mm)  seed variance (cm^2)  depth (mm)  across (mm)
--------  ---------  ---------------  --------  --------  --------------  --------------------  ----------  -----------
shoulder      1.000         0.000000     1.000     1.000           0.567              0.003976       0.250        0.750
elbow         2.500         0.012500     4.000     2.739           0.496              0.002582       0.750        1.750
wrist         5.750         0.066875     9.000     6.305           0.552              0.009226       4.000        3.182
frames: 4 evaluated of 4 in the ground truth, 0 missing, 0 skipped
"""
EXPECTED_MARKDOWN = """\
| joint | mean (mm) | variance (cm^2) | max (mm) | RMS (mm) | seed mean (mm) | seed variance (cm^2) | depth (mm) | across (mm) |
|---|---:|---:|---:|---:|---:|---:|---:|---:|
| shoulder | 1.000 | 0.000000 | 1.000 | 1.000 | 0.567 | 0.003976 | 0.250 | 0.750 |
| elbow | 2.500 | 0.012500 | 4.000 | 2.739 | 0.496 | 0.002582 | 0.750 | 1.750 |
| wrist | 5.750 | 0.066875 | 9.000 | 6.305 | 0.552 | 0.009226 | 4.000 | 3.182 |

frames: 4 evaluated of 4 in the ground truth, 0 missing, 0 skipped
"""


def joints_csv(positions, columns="frame,joint,x,y,z", drop=(), rename=None):
    """joints.csv text from {joint: [(x, y, z) per frame]}; repr keeps every digit."""
    rename = rename or {}
    lines = [columns]
    extra = len(columns.split(",")) - 5
    for frame in range(4):
        if frame in drop:
            continue
        for joint, track in positions.items():
            if (frame, joint) in drop:
                continue
            fields = [str(frame), rename.get(joint, joint)] + [repr(c) for c in track[frame]]
            fields += [repr(100.0 + frame)] * extra  # u, v: not evaluated
            lines.append(",".join(fields))
    return "\n".join(lines) + "\n"


def tracked():
    return {joint: [tuple(t + o * 1e-3 for t, o in zip(TRUTH[joint][f], OFFSETS_MM[joint][f]))
                    for f in range(4)] for joint in JOINTS}


def fixture(root, track_text=None, truth_text=None, stats=None):
    """Writes ROOT/truth/ground_truth/joints.csv and ROOT/track/joints.csv (+ stats.csv);
    returns (track_dir, truth_dir)."""
    truth_dir, track_dir = os.path.join(root, "truth"), os.path.join(root, "track")
    write_text(os.path.join(truth_dir, "ground_truth", "joints.csv"),
               truth_text or joints_csv(TRUTH, "frame,joint,x,y,z,u,v"))
    write_text(os.path.join(track_dir, "joints.csv"), track_text or joints_csv(tracked()))
    if stats is not None:
        write_text(os.path.join(track_dir, "stats.csv"), stats)
    return track_dir, truth_dir


def run_main(*args):
    """(exit status, stdout, stderr) of evaluate.main, run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = evaluate.main([str(a) for a in args])
        except SystemExit as exit_:  # argparse's usage errors
            code = exit_.code
    return code, out.getvalue(), err.getvalue()


def assert_bad_input(args, path, *fragments):
    """Exit 2 with one line on stderr that names `path` and every fragment."""
    code, out, err = run_main(*args)
    assert code == 2, err
    assert out == ""
    assert err.count("\n") == 1, err
    assert err.startswith(f"evaluate: error: {path}: "), err
    for fragment in fragments:
        assert fragment in err


def read_figures(path):
    with open(path, encoding="utf-8") as stream:
        lines = stream.read().splitlines()
    assert lines[0] == "joint,frames,mean_mm,variance_cm2,max_mm,rms_mm,depth_mm,across_mm"
    figures = {}
    for line in lines[1:]:
        joint, frames, *values = line.split(",")
        figures[joint] = (int(frames),) + tuple(float(v) for v in values)
    return figures


def assert_figures(figures, expected):
    assert list(figures) == list(expected)  # the truth's joint order
    for joint, values in expected.items():
        assert figures[joint][0] == values[0], joint
        for name, got, want in zip(evaluate.CSV_HEADER[2:], figures[joint][1:], values[1:]):
            assert abs(got - want) <= 1e-9, f"{joint} {name}: {got} != {want}"


class EvaluateTest:
    # ---- the figures --------------------------------------------------------

    def test_known_values(self, tmp_path):
        track, truth = fixture(tmp_path)
        out_csv = os.path.join(tmp_path, "out.csv")
        code, out, err = run_main(track, "--truth", truth, "--csv", out_csv)
        assert (code, err) == (0, "")
        assert_figures(read_figures(out_csv), EXPECTED)
        evaluation = evaluate.evaluate(track, truth)
        assert_figures({e.joint: tuple(e)[1:] for e in evaluation.joints}, EXPECTED)

    def test_plain_table(self, tmp_path):
        track, truth = fixture(tmp_path)
        assert run_main(track, "--truth", truth) == (0, EXPECTED_TABLE, "")

    def test_markdown_file(self, tmp_path):
        track, truth = fixture(tmp_path)
        out_md = os.path.join(tmp_path, "table.md")
        code, out, _ = run_main(track, "--truth", truth, "--markdown", out_md)
        assert (code, out) == (0, EXPECTED_TABLE)
        with open(out_md, encoding="utf-8") as stream:
            assert stream.read() == EXPECTED_MARKDOWN

    def test_csv_file_rows(self, tmp_path):
        track, truth = fixture(tmp_path)
        out_csv = os.path.join(tmp_path, "out.csv")
        assert run_main(track, "--truth", truth, "--csv", out_csv)[0] == 0
        with open(out_csv, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
        assert lines[0] == "joint,frames,mean_mm,variance_cm2,max_mm,rms_mm,depth_mm,across_mm"
        assert [line.split(",")[:2] for line in lines[1:]] == \
            [["shoulder", "4"], ["elbow", "4"], ["wrist", "4"]]
        # Every digit, not the table's rounding: floats that round-trip.
        for line in lines[1:]:
            assert [repr(float(v)) for v in line.split(",")[2:]] == line.split(",")[2:]

    def test_seed_column_only_for_seed_joints(self, tmp_path):
        rename = {"wrist": "hand"}
        track, truth = fixture(tmp_path,
                               track_text=joints_csv(tracked(), rename=rename),
                               truth_text=joints_csv(TRUTH, "frame,joint,x,y,z,u,v", rename=rename))
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 0
        assert ("\nhand          5.750         0.066875     9.000     6.305"
                "               -                     -       4.000        3.182\n") in out

    def test_depth_and_across(self, tmp_path):
        # One joint off by 3 mm along the optical axis (z) and 4 mm across it
        # (x): depth 3, across 4, 3-D 5; the others exact. Every frame the same.
        offset = {"shoulder": (4, 0, 3), "elbow": (0, 0, 0), "wrist": (0, 0, 0)}
        track_positions = {joint: [tuple(t + o * 1e-3 for t, o in zip(p, offset[joint]))
                                   for p in TRUTH[joint]] for joint in JOINTS}
        track, truth = fixture(tmp_path, track_text=joints_csv(track_positions))
        out_csv = os.path.join(tmp_path, "out.csv")
        out_md = os.path.join(tmp_path, "table.md")
        code, out, err = run_main(track, "--truth", truth, "--csv", out_csv, "--markdown", out_md)
        assert (code, err) == (0, "")
        exact = (4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert_figures(read_figures(out_csv), {"shoulder": (4, 5.0, 0.0, 5.0, 5.0, 3.0, 4.0),
                                               "elbow": exact, "wrist": exact})
        # The last two columns of the table and the Markdown: depth, then across.
        shoulder = out.splitlines()[2].split()
        assert (shoulder[0], shoulder[1], shoulder[-2:]) == ("shoulder", "5.000",
                                                             ["3.000", "4.000"])
        with open(out_md, encoding="utf-8") as stream:
            md = stream.read().splitlines()
        assert md[0].endswith("| depth (mm) | across (mm) |")
        assert md[2].startswith("| shoulder | 5.000 |")
        assert md[2].endswith("| 3.000 | 4.000 |")

    def test_joint_order_of_the_tracker_does_not_matter(self, tmp_path):
        reordered = {joint: tracked()[joint] for joint in reversed(JOINTS)}
        track, truth = fixture(tmp_path, track_text=joints_csv(reordered))
        assert run_main(track, "--truth", truth) == (0, EXPECTED_TABLE, "")

    # ---- thresholds -----------------------------------------------------------

    def test_thresholds_pass(self, tmp_path):
        track, truth = fixture(tmp_path)
        code, out, _ = run_main(track, "--truth", truth, "--max-mean", "all=5.8",
                                "--max-mean", "shoulder=1.01", "--max-var", "wrist=0.07",
                                "--max-var", "all=0.067", "--max-max", "elbow=4.001")
        assert (code, out) == (0, EXPECTED_TABLE)

    def test_thresholds_fail(self, tmp_path):
        track, truth = fixture(tmp_path)
        code, out, err = run_main(track, "--truth", truth, "--max-mean", "wrist=5.5",
                                  "--max-mean", "elbow=3", "--max-var", "elbow=0.01",
                                  "--max-max", "all=8")
        assert (code, err) == (1, "")
        assert out == (EXPECTED_TABLE +
                       "FAIL wrist mean 5.75 mm > 5.5 mm\n"
                       "FAIL elbow variance 0.0125 cm^2 > 0.01 cm^2\n"
                       "FAIL wrist max 9 mm > 8 mm\n")

    def test_threshold_all_names_every_joint(self, tmp_path):
        track, truth = fixture(tmp_path)
        code, out, _ = run_main(track, "--truth", truth, "--max-mean", "all=0.5")
        assert code == 1
        assert out.splitlines()[-3:] == ["FAIL shoulder mean 1 mm > 0.5 mm",
                                         "FAIL elbow mean 2.5 mm > 0.5 mm",
                                         "FAIL wrist mean 5.75 mm > 0.5 mm"]

    def test_value_just_above_limit_prints_above_it(self):
        assert evaluate._shown(0.5500001, 0.55) == "0.5500001"
        assert evaluate._shown(0.61, 0.55) == "0.61"

    # ---- missing, skipped and lost frames ----------------------------------

    def test_missing_frame_fails(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={2}))
        out_csv = os.path.join(tmp_path, "out.csv")
        code, out, _ = run_main(track, "--truth", truth, "--csv", out_csv)
        assert code == 1
        lines = out.splitlines()
        assert lines[-2] == ("frames: 3 evaluated of 4 in the ground truth, 1 missing, "
                             "0 skipped")
        assert lines[-1] == ("FAIL 1 frame of the ground truth without a row in "
                             f"{os.path.join(track, 'joints.csv')} (frame 2)")
        # The figures cover the frames that are there: elbow 1, 2, 4 mm.
        figures = read_figures(out_csv)
        assert figures["elbow"][0] == 3
        assert abs(figures["elbow"][1] - 7 / 3) <= 1e-9
        assert abs(figures["wrist"][3] - 9.0) <= 1e-9

    def test_several_missing_frames(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={0, 3}))
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 1
        assert out.splitlines()[-1].startswith("FAIL 2 frames of the ground truth "), out
        assert out.endswith("(frames 0, 3)\n"), out

    def test_skipped_frame_is_not_a_failure(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={2}),
                               stats="frame,status\n0,ok\n1,ok\n2,skipped\n3,ok\n")
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 0, out
        assert out.splitlines()[-1] == ("frames: 3 evaluated of 4 in the ground truth, "
                                        "0 missing, 1 skipped; 0 lost (stats.csv)")

    def test_lost_frame_without_row_is_still_missing(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={2}),
                               stats="frame,status\n0,ok\n1,ok\n2,lost\n3,ok\n")
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 1
        assert "FAIL 1 frame of the ground truth" in out

    def test_lost_count_and_max_lost(self, tmp_path):
        stats = ("frame,status,ms,iterations,points,residual_rms\n0,ok,31.5,4,812,1.25\n"
                 "1,lost,40,20,90,9.5\n2,lost,41,20,80,9.75\n3,ok,30,5,800,1.5\n")
        track, truth = fixture(tmp_path, stats=stats)
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 0
        assert out.splitlines()[-1] == ("frames: 4 evaluated of 4 in the ground truth, "
                                        "0 missing, 0 skipped; 2 lost (stats.csv)")
        # Lost frames that have rows are still evaluated.
        assert out.splitlines()[:-1] == EXPECTED_TABLE.splitlines()[:-1]
        assert run_main(track, "--truth", truth, "--max-lost", "2")[0] == 0
        code, out, _ = run_main(track, "--truth", truth, "--max-lost", "1")
        assert code == 1
        assert out.splitlines()[-1] == "FAIL lost 2 frames > 1"

    def test_frames_a_live_source_dropped_are_not_missing(self, tmp_path):
        # Frames 1 and 2 never reached the tracker: frame 3's row says 2 were dropped.
        stats = "frame,status,dropped\n0,ok,0\n3,ok,2\n"
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={1, 2}), stats=stats)
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 0, out
        assert out.splitlines()[-1] == ("frames: 2 evaluated of 4 in the ground truth, "
                                        "0 missing, 0 skipped, 2 dropped by the live "
                                        "source; 0 lost (stats.csv)")
        assert run_main(track, "--truth", truth, "--max-dropped", "2")[0] == 0
        code, out, _ = run_main(track, "--truth", truth, "--max-dropped", "1")
        assert code == 1
        assert out.splitlines()[-1] == "FAIL dropped 2 frames > 1"
        # A drop count that does not cover a gap leaves the rest missing.
        stats = "frame,status,dropped\n0,ok,0\n3,ok,1\n"
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={1, 2}), stats=stats)
        code, out, _ = run_main(track, "--truth", truth)
        assert code == 1
        assert "(frame 1)" in out.splitlines()[-1]

    def test_first_frames_only(self, tmp_path):
        track, truth = fixture(tmp_path, stats="frame,status\n0,ok\n1,ok\n2,ok\n3,lost\n")
        out_csv = os.path.join(tmp_path, "out.csv")
        code, out, _ = run_main(track, "--truth", truth, "--first", "2", "--csv", out_csv)
        assert code == 0, out
        assert out.splitlines()[-1] == ("frames: 2 evaluated of 2 in the ground truth, "
                                        "0 missing, 0 skipped; 0 lost (stats.csv)")
        assert abs(read_figures(out_csv)["wrist"][1] - 3.5) <= 1e-9  # 5, 2

    def test_max_lost_needs_stats(self, tmp_path):
        track, truth = fixture(tmp_path)
        assert_bad_input([track, "--truth", truth, "--max-lost", "0"],
                         os.path.join(track, "stats.csv"), "no such file")

    # ---- bad input: exit 2, one line naming the file -----------------------

    def test_mismatched_joints(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), rename={"wrist": "hand"}))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "joints differ", "no wrist", "unknown hand")
        fewer = {joint: tracked()[joint] for joint in JOINTS[:2]}
        track, truth = fixture(tmp_path, track_text=joints_csv(fewer))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "no wrist")

    def test_joint_missing_in_one_frame(self, tmp_path):
        track, truth = fixture(tmp_path, track_text=joints_csv(tracked(), drop={(1, "elbow")}))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "'elbow' has no row in frame 1")

    def test_missing_files(self, tmp_path):
        track, truth = fixture(tmp_path)
        os.remove(os.path.join(track, "joints.csv"))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"))
        assert_bad_input([track, "--truth", track],
                         os.path.join(track, "ground_truth", "joints.csv"))

    def test_malformed_and_non_finite(self, tmp_path):
        text = joints_csv(tracked())
        track, truth = fixture(tmp_path, track_text=text.replace("\n2,elbow,", "\n2,elbow,x", 1))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "line 9", "column 'x'", "not a number")
        bad = tracked()
        bad["elbow"][2] = (math.inf, 0.0, 1.0)
        track, truth = fixture(tmp_path, track_text=joints_csv(bad))
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "line 9", "not finite")
        bad = dict(TRUTH, wrist=TRUTH["wrist"][:3] + [(0.16, math.nan, 1.39)])
        track, truth = fixture(tmp_path, truth_text=joints_csv(bad))
        assert_bad_input([track, "--truth", truth],
                         os.path.join(truth, "ground_truth", "joints.csv"), "column 'y'",
                         "not finite")
        track, truth = fixture(tmp_path, track_text="frame,joint,x,z,y\n0,shoulder,1,2,3\n")
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "header")

    def test_frame_not_in_truth(self, tmp_path):
        extra = joints_csv(tracked()) + "7,shoulder,0,0,1\n7,elbow,0,0,1\n7,wrist,0,0,1\n"
        track, truth = fixture(tmp_path, track_text=extra)
        assert_bad_input([track, "--truth", truth], os.path.join(track, "joints.csv"),
                         "frame 7 is not in")

    def test_bad_stats(self, tmp_path):
        track, truth = fixture(tmp_path, stats="frame,status\n0,ok\n1,fine\n")
        assert_bad_input([track, "--truth", truth], os.path.join(track, "stats.csv"),
                         "frame 1", "'fine'")
        track, truth = fixture(tmp_path, stats="frame,ms\n0,3\n")
        assert_bad_input([track, "--truth", truth], os.path.join(track, "stats.csv"),
                         "header")
        track, truth = fixture(tmp_path, stats="frame,status,ms\n0,ok,x\n")
        assert_bad_input([track, "--truth", truth], os.path.join(track, "stats.csv"),
                         "column 'ms'")
        track, truth = fixture(tmp_path, stats="frame,status\n0,ok\n9,ok\n")
        assert_bad_input([track, "--truth", truth], os.path.join(track, "stats.csv"),
                         "frame 9 is not in")

    def test_threshold_for_unknown_joint(self, tmp_path):
        track, truth = fixture(tmp_path)
        assert_bad_input([track, "--truth", truth, "--max-var", "hand=1"],
                         os.path.join(truth, "ground_truth", "joints.csv"),
                         "no joint 'hand'", "--max-var hand=1")

    def test_bad_command_line(self, tmp_path):
        track, truth = fixture(tmp_path)
        for bad in (["--max-mean", "wrist"], ["--max-mean", "=1"], ["--max-var", "wrist=nan"],
                    ["--max-max", "wrist=-1"], ["--max-lost", "-1"], ["--max-lost", "1.5"]):
            code, _, err = run_main(track, "--truth", truth, *bad)
            assert code == 2, bad
            assert "error:" in err
        assert run_main(track)[0] == 2  # --truth is required

    def test_unwritable_output(self, tmp_path):
        track, truth = fixture(tmp_path)
        path = os.path.join(tmp_path, "no", "such", "folder", "out.csv")
        assert_bad_input([track, "--truth", truth, "--csv", path], path, "cannot write")

    # ---- the script as a program ---------------------------------------------

    def test_script(self, tmp_path, analysis_scripts):
        # python/evaluate.py from another folder: it finds the package beside itself.
        script = os.path.join(analysis_scripts, "evaluate.py")
        track, truth = fixture(tmp_path)
        result = run(sys.executable, script, track, "--truth", truth, cwd=tmp_path, timeout=30)
        assert (result.returncode, result.stdout, result.stderr) == (0, EXPECTED_TABLE, "")
        result = run(sys.executable, script, track, "--truth", truth, "--max-max", "wrist=8.5",
                     cwd=tmp_path, timeout=30)
        assert result.returncode == 1
        assert result.stdout.endswith("\nFAIL wrist max 9 mm > 8.5 mm\n"), result.stdout
        result = run(sys.executable, script, "--help", cwd=tmp_path, timeout=30)
        assert result.returncode == 0
        assert "--max-lost" in result.stdout


class StatsSchemaTest:
    """csv_files.STATS and read_stats, which evaluate.py relies on."""

    def test_stats(self, tmp_path):
        path = write_text(os.path.join(tmp_path, "stats.csv"),
                          "frame,status,ms,residual_rms\n0,ok,12.5,1\n1,lost,13,2\n"
                          "3,skipped,0,0\n")
        assert csv_files.schema_for(path) is csv_files.STATS
        table = csv_files.read_stats(path)
        assert table["status"] == ["ok", "lost", "skipped"]
        assert table["frame"].tolist() == [0, 1, 3]
        assert table["ms"].tolist() == [12.5, 13, 0]
        bad = write_text(os.path.join(tmp_path, "bad", "stats.csv"),
                         "frame,status\n0,ok\n0,ok\n")
        with pytest.raises(csv_files.CsvError):
            csv_files.read_stats(bad)

