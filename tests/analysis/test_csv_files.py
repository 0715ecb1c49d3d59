"""Unit tests of mimic_analysis/csv_files.py (the CSV schemas; mimic_csv.py runs it) on
small fixture files."""

import math

import numpy as np
import pytest

from mimic_analysis import csv_files

GOOD_JOINTS = """frame,joint,x,y,z,u,v
0,shoulder,-0.198,-0.267673469,1.45,230.126897,118.677734
0,elbow,-0.0669883816,0.0132819645,1.44999999,289.26283,245.495204
1,shoulder,-0.195644411,-0.266962278,1.4510052,231.251339,119.08223
1,elbow,-0.068,0.0155,1.4536608,288.4,246.1
2,shoulder,-0.19,-0.26,1.452,233,120
2,elbow,-0.069,0.016,1.455,288,247
"""


class MimicCsvTest:
    def assert_csv_error(self, path, *fragments, reader=csv_files.read_joints):
        """The error is one line, names the file and every fragment (column, line...)."""
        with pytest.raises(csv_files.CsvError) as caught:
            reader(path)
        message = str(caught.value)
        assert "\n" not in message
        assert message.startswith(path + ": "), message
        for fragment in fragments:
            assert fragment in message
        return message

    def test_good_joints(self, write):
        track = csv_files.read_joints(write("joints.csv", GOOD_JOINTS))
        np.testing.assert_array_equal(track.frames, [0, 1, 2])
        assert list(track.positions) == ["shoulder", "elbow"]  # file order
        assert track.positions["elbow"].shape == (3, 3)
        np.testing.assert_allclose(track.positions["shoulder"][1], [-0.195644411, -0.266962278,
                                                                    1.4510052])
        assert sorted(track.columns["elbow"]) == ["u", "v"]
        np.testing.assert_allclose(track.columns["elbow"]["u"], [289.26283, 288.4, 288])
        frames, positions, columns = track  # unpacks like a tuple too
        assert positions is track.positions

    def test_tracker_joints_with_uncertainty(self, write):
        # mimic-track's joints.csv: the truth's columns, then each joint's sigma
        # along x, y, z (m) and in the image (px); nan where not known.
        required, further = csv_files.read_columns_file()["joints.csv"]
        header = ",".join(required + further)
        assert header == "frame,joint,x,y,z,u,v,sigma_x,sigma_y,sigma_z,sigma_px"
        path = write("joints.csv", header + "\n"
                     "0,shoulder,-0.198,-0.267,1.45,230.1,118.6,0,0,0,0\n"
                     "0,elbow,-0.067,0.013,1.45,289.2,245.4,0,0,0,0\n"
                     "1,shoulder,-0.196,-0.266,1.451,231.2,119.1,0.0004,0.0005,0.002,0.31\n"
                     "1,elbow,-0.068,0.015,1.452,288.4,246.1,0.0009,0.001,0.004,nan\n")
        track = csv_files.read_joints(path)
        assert track.has_sigma()
        np.testing.assert_allclose(track.sigma("shoulder"), [[0, 0, 0], [0.0004, 0.0005, 0.002]])
        assert track.sigma("elbow").shape == (2, 3)
        np.testing.assert_allclose(track.sigma_px("shoulder"), [0, 0.31])
        assert math.isnan(track.sigma_px("elbow")[1])
        assert sorted(track.columns["elbow"]) == sorted(["u", "v", "sigma_x", "sigma_y",
                                                         "sigma_z", "sigma_px"])

    def test_joints_without_uncertainty(self, write):
        # The ground truth's (and older tracks'): no sigma to give.
        track = csv_files.read_joints(write("joints.csv", GOOD_JOINTS))
        assert not track.has_sigma()
        assert track.sigma("elbow") is None and track.sigma_px("elbow") is None

    def test_uncertainty_is_checked(self, write):
        header = "frame,joint,x,y,z,u,v,sigma_x,sigma_y,sigma_z,sigma_px\n"
        negative = write("joints.csv", header + "0,a,0,0,1,5,5,0.001,-0.002,0.001,0.5\n")
        self.assert_csv_error(negative, "frame 0", "joint 'a'", "column 'sigma_y'", "negative")
        infinite = write("joints.csv", header + "0,a,0,0,1,5,5,0.001,0.002,inf,0.5\n")
        self.assert_csv_error(infinite, "line 2", "column 'sigma_z'", "not finite")
        # nan is "not known" only in the sigma columns.
        unknown = write("joints.csv", header + "0,a,0,0,1,5,5,nan,nan,nan,nan\n")
        assert np.isnan(csv_files.read_joints(unknown).sigma("a")).all()

    def test_only_required_columns(self, write):
        path = write("joints.csv", "frame,joint,x,y,z\n0,a,1,2,3\n1,a,1,2,4\n")
        track = csv_files.read_joints(path)
        assert track.columns["a"] == {}
        np.testing.assert_array_equal(track.positions["a"][:, 2], [3, 4])

    def test_blank_trailing_line_and_spaces(self, write):
        path = write("joints.csv", "frame, joint, x, y, z\n0, a, 1, 2, 3\n\n")
        assert csv_files.read_joints(path).positions["a"].tolist() == [[1, 2, 3]]

    def test_bad_header(self, write):
        path = write("joints.csv",
                     GOOD_JOINTS.replace("frame,joint,x,y,z", "frame,joint,x,z,y"))
        self.assert_csv_error(path, "header", "'z'", "'y'")

    def test_missing_column(self, write):
        path = write("joints.csv", "frame,joint,x,y\n0,a,1,2\n")
        self.assert_csv_error(path, "header", "missing column 'z'")

    def test_empty_file(self, write):
        self.assert_csv_error(write("joints.csv", ""), "empty")
        self.assert_csv_error(write("joints.csv", "frame,joint,x,y,z\n"), "no rows")

    def test_duplicate_column(self, write):
        path = write("joints.csv", "frame,joint,x,y,z,u,u\n0,a,1,2,3,4,5\n")
        self.assert_csv_error(path, "header", "'u' appears twice")

    def test_nan(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace("1.4510052", "nan"))
        self.assert_csv_error(path, "line 4", "column 'z'", "not finite")

    def test_infinity_in_extra_column(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace("288.4", "inf"))
        self.assert_csv_error(path, "line 5", "column 'u'", "not finite")

    def test_not_a_number(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace("-0.068", "left"))
        self.assert_csv_error(path, "line 5", "column 'x'", "not a number")

    def test_empty_field(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace("-0.068", ""))
        self.assert_csv_error(path, "line 5", "column 'x'")

    def test_short_row(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace(",246.1", ""))
        self.assert_csv_error(path, "line 5", "6 fields", "7")

    def test_frame_not_integer(self, write):
        path = write("joints.csv", "frame,joint,x,y,z\n0.5,a,1,2,3\n")
        self.assert_csv_error(path, "line 2", "column 'frame'", "not an integer")

    def test_frames_not_increasing(self, write):
        lines = GOOD_JOINTS.splitlines()
        shuffled = "\n".join(lines[:1] + lines[3:5] + lines[1:3] + lines[5:]) + "\n"
        path = write("joints.csv", shuffled)
        self.assert_csv_error(path, "line 4", "column 'frame'", "not increasing")

    def test_joint_twice_in_a_frame(self, write):
        path = write("joints.csv", GOOD_JOINTS.replace("1,elbow", "1,shoulder"))
        self.assert_csv_error(path, "line 5", "column 'joint'", "'shoulder' twice in frame 1")

    def test_joint_missing_in_a_frame(self, write):
        row = "1,elbow,-0.068,0.0155,1.4536608,288.4,246.1\n"
        path = write("joints.csv", GOOD_JOINTS.replace(row, ""))
        self.assert_csv_error(path, "column 'joint'", "'elbow'", "frame 1")

    def test_read_csv_poses(self, write):
        path = write("poses.csv", "frame,link,tx,ty,tz,rx,ry,rz\n"
                                  "0,upper_arm,0,0,1,0.1,0.2,0.3\n"
                                  "0,forearm,0,0.3,1,0,0,0\n")
        table = csv_files.read_csv(path, csv_files.POSES)
        assert len(table) == 2
        assert table.key_names() == ["upper_arm", "forearm"]
        np.testing.assert_array_equal(table["ty"], [0, 0.3])
        np.testing.assert_array_equal(table["frame"], [0, 0])
        frames, rows = csv_files.per_key_rows(table)
        assert list(rows) == ["upper_arm", "forearm"]

    def test_poses_take_no_extra_column(self, write):
        path = write("poses.csv", "frame,link,tx,ty,tz,rx,ry,rz,w\n0,a,0,0,1,0,0,0,1\n")
        self.assert_csv_error(path, "header", "unexpected column 'w'",
                              reader=lambda p: csv_files.read_csv(p, csv_files.POSES))

    def test_motion_schema_by_name(self):
        assert csv_files.schema_for("/x/ground_truth/motion.csv") is csv_files.MOTION
        assert csv_files.MOTION.columns[2:] == ("dtx", "dty", "dtz", "drx", "dry", "drz")
        with pytest.raises(csv_files.CsvError):
            csv_files.schema_for("other.csv")

    def test_schema_without_key(self, write):
        # A per-frame file, as stats.csv will be: a repeated frame is an error.
        schema = csv_files.Schema("stats.csv", ("frame", "ms"), key=None, text=("status",),
                                  extra=True)
        good = write("stats.csv", "frame,ms,status\n0,12.5,ok\n1,13,lost\n")
        table = csv_files.read_csv(good, schema)
        assert table["status"] == ["ok", "lost"]
        np.testing.assert_array_equal(table["ms"], [12.5, 13])
        bad = write("stats.csv", "frame,ms,status\n0,12.5,ok\n0,13,ok\n")
        self.assert_csv_error(bad, "line 3", "frame 0 repeated",
                              reader=lambda p: csv_files.read_csv(p, schema))

    def test_schemas_are_the_shared_definition(self, write):
        # data/csv_columns.txt is what the C++ writers are generated from
        # (tests/test_csv_columns.cc checks that side): the same columns here.
        defined = csv_files.read_columns_file()
        assert set(defined) == set(csv_files.SCHEMAS)
        for name, (required, further) in defined.items():
            schema = csv_files.SCHEMAS[name]
            assert schema.columns == required, name
            assert schema.extra == bool(further), name
        # What a tracker writes, header and all, reads back.
        header = ",".join(defined["stats.csv"][0] + defined["stats.csv"][1])
        path = write("stats.csv", header + "\n0,ok,0,1.5,0.1,0.2,1.2,3,100,0.5,"
                                  "5012.25,1.75,0,\n1,lost,0.033,2,0.1,0.2,1.7,4,9,31,nan,nan,2,"
                                  "forearm: 9 observation points\n")
        table = csv_files.read_stats(path)
        assert list(table["status"]) == ["ok", "lost"]
        assert list(table["dropped"]) == [0, 2]
        assert math.isnan(table["latency_ms"][1])
        assert table["message"][1] == "forearm: 9 observation points"

    def test_command_line(self, write):
        good = write("joints.csv", GOOD_JOINTS)
        bad = write("poses.csv", "frame,link,tx\n")
        assert csv_files.main([good]) == 0
        assert csv_files.main([good, bad]) == 1

