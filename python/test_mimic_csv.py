#!/usr/bin/python3
"""Unit tests of mimic_csv.py on small fixture files.

  test_mimic_csv.py [--tmp DIR] [unittest options]

Fixtures are written to a fresh folder under DIR (default: the system's
temporary folder), removed afterwards when every test passed.
"""

import argparse
import math
import os
import shutil
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mimic_csv  # noqa: E402

TMP_ROOT = None  # set by main()

GOOD_JOINTS = """frame,joint,x,y,z,u,v
0,shoulder,-0.198,-0.267673469,1.45,230.126897,118.677734
0,elbow,-0.0669883816,0.0132819645,1.44999999,289.26283,245.495204
1,shoulder,-0.195644411,-0.266962278,1.4510052,231.251339,119.08223
1,elbow,-0.068,0.0155,1.4536608,288.4,246.1
2,shoulder,-0.19,-0.26,1.452,233,120
2,elbow,-0.069,0.016,1.455,288,247
"""


class MimicCsvTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="mimic_csv-", dir=TMP_ROOT)

    def write(self, name, text):
        folder = os.path.join(self.dir, self.id().rsplit(".", 1)[-1])
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, name)
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(text)
        return path

    def assertCsvError(self, path, *fragments, reader=mimic_csv.read_joints):
        """The error is one line, names the file and every fragment (column, line...)."""
        with self.assertRaises(mimic_csv.CsvError) as caught:
            reader(path)
        message = str(caught.exception)
        self.assertNotIn("\n", message)
        self.assertTrue(message.startswith(path + ": "), message)
        for fragment in fragments:
            self.assertIn(fragment, message)
        return message

    def test_good_joints(self):
        track = mimic_csv.read_joints(self.write("joints.csv", GOOD_JOINTS))
        np.testing.assert_array_equal(track.frames, [0, 1, 2])
        self.assertEqual(list(track.positions), ["shoulder", "elbow"])  # file order
        self.assertEqual(track.positions["elbow"].shape, (3, 3))
        np.testing.assert_allclose(track.positions["shoulder"][1], [-0.195644411, -0.266962278,
                                                                    1.4510052])
        self.assertEqual(sorted(track.columns["elbow"]), ["u", "v"])
        np.testing.assert_allclose(track.columns["elbow"]["u"], [289.26283, 288.4, 288])
        frames, positions, columns = track  # unpacks like a tuple too
        self.assertIs(positions, track.positions)

    def test_only_required_columns(self):
        path = self.write("joints.csv", "frame,joint,x,y,z\n0,a,1,2,3\n1,a,1,2,4\n")
        track = mimic_csv.read_joints(path)
        self.assertEqual(track.columns["a"], {})
        np.testing.assert_array_equal(track.positions["a"][:, 2], [3, 4])

    def test_blank_trailing_line_and_spaces(self):
        path = self.write("joints.csv", "frame, joint, x, y, z\n0, a, 1, 2, 3\n\n")
        self.assertEqual(mimic_csv.read_joints(path).positions["a"].tolist(), [[1, 2, 3]])

    def test_bad_header(self):
        path = self.write("joints.csv",
                          GOOD_JOINTS.replace("frame,joint,x,y,z", "frame,joint,x,z,y"))
        self.assertCsvError(path, "header", "'z'", "'y'")

    def test_missing_column(self):
        path = self.write("joints.csv", "frame,joint,x,y\n0,a,1,2\n")
        self.assertCsvError(path, "header", "missing column 'z'")

    def test_empty_file(self):
        self.assertCsvError(self.write("joints.csv", ""), "empty")
        self.assertCsvError(self.write("joints.csv", "frame,joint,x,y,z\n"), "no rows")

    def test_duplicate_column(self):
        path = self.write("joints.csv", "frame,joint,x,y,z,u,u\n0,a,1,2,3,4,5\n")
        self.assertCsvError(path, "header", "'u' appears twice")

    def test_nan(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace("1.4510052", "nan"))
        self.assertCsvError(path, "line 4", "column 'z'", "not finite")

    def test_infinity_in_extra_column(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace("288.4", "inf"))
        self.assertCsvError(path, "line 5", "column 'u'", "not finite")

    def test_not_a_number(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace("-0.068", "left"))
        self.assertCsvError(path, "line 5", "column 'x'", "not a number")

    def test_empty_field(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace("-0.068", ""))
        self.assertCsvError(path, "line 5", "column 'x'")

    def test_short_row(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace(",246.1", ""))
        self.assertCsvError(path, "line 5", "6 fields", "7")

    def test_frame_not_integer(self):
        path = self.write("joints.csv", "frame,joint,x,y,z\n0.5,a,1,2,3\n")
        self.assertCsvError(path, "line 2", "column 'frame'", "not an integer")

    def test_frames_not_increasing(self):
        lines = GOOD_JOINTS.splitlines()
        shuffled = "\n".join(lines[:1] + lines[3:5] + lines[1:3] + lines[5:]) + "\n"
        path = self.write("joints.csv", shuffled)
        self.assertCsvError(path, "line 4", "column 'frame'", "not increasing")

    def test_joint_twice_in_a_frame(self):
        path = self.write("joints.csv", GOOD_JOINTS.replace("1,elbow", "1,shoulder"))
        self.assertCsvError(path, "line 5", "column 'joint'", "'shoulder' twice in frame 1")

    def test_joint_missing_in_a_frame(self):
        row = "1,elbow,-0.068,0.0155,1.4536608,288.4,246.1\n"
        path = self.write("joints.csv", GOOD_JOINTS.replace(row, ""))
        self.assertCsvError(path, "column 'joint'", "'elbow'", "frame 1")

    def test_read_csv_poses(self):
        path = self.write("poses.csv", "frame,link,tx,ty,tz,rx,ry,rz\n"
                                       "0,upper_arm,0,0,1,0.1,0.2,0.3\n"
                                       "0,forearm,0,0.3,1,0,0,0\n")
        table = mimic_csv.read_csv(path, mimic_csv.POSES)
        self.assertEqual(len(table), 2)
        self.assertEqual(table.key_names(), ["upper_arm", "forearm"])
        np.testing.assert_array_equal(table["ty"], [0, 0.3])
        np.testing.assert_array_equal(table["frame"], [0, 0])
        frames, rows = mimic_csv.per_key_rows(table)
        self.assertEqual(list(rows), ["upper_arm", "forearm"])

    def test_poses_take_no_extra_column(self):
        path = self.write("poses.csv", "frame,link,tx,ty,tz,rx,ry,rz,w\n0,a,0,0,1,0,0,0,1\n")
        self.assertCsvError(path, "header", "unexpected column 'w'",
                            reader=lambda p: mimic_csv.read_csv(p, mimic_csv.POSES))

    def test_motion_schema_by_name(self):
        self.assertIs(mimic_csv.schema_for("/x/ground_truth/motion.csv"), mimic_csv.MOTION)
        self.assertEqual(mimic_csv.MOTION.columns[2:], ("dtx", "dty", "dtz", "drx", "dry", "drz"))
        with self.assertRaises(mimic_csv.CsvError):
            mimic_csv.schema_for("other.csv")

    def test_schema_without_key(self):
        # A per-frame file, as stats.csv will be: a repeated frame is an error.
        schema = mimic_csv.Schema("stats.csv", ("frame", "ms"), key=None, text=("status",),
                                  extra=True)
        good = self.write("stats.csv", "frame,ms,status\n0,12.5,ok\n1,13,lost\n")
        table = mimic_csv.read_csv(good, schema)
        self.assertEqual(table["status"], ["ok", "lost"])
        np.testing.assert_array_equal(table["ms"], [12.5, 13])
        bad = self.write("stats.csv", "frame,ms,status\n0,12.5,ok\n0,13,ok\n")
        self.assertCsvError(bad, "line 3", "frame 0 repeated",
                            reader=lambda p: mimic_csv.read_csv(p, schema))

    def test_schemas_are_the_shared_definition(self):
        # data/csv_columns.txt is what the C++ writers are generated from
        # (tests/test_csv_columns.cc checks that side): the same columns here.
        defined = mimic_csv.read_columns_file()
        self.assertEqual(set(defined), set(mimic_csv.SCHEMAS))
        for name, (required, further) in defined.items():
            schema = mimic_csv.SCHEMAS[name]
            self.assertEqual(schema.columns, required, name)
            self.assertEqual(schema.extra, bool(further), name)
        # What a tracker writes, header and all, reads back.
        header = ",".join(defined["stats.csv"][0] + defined["stats.csv"][1])
        path = self.write("stats.csv", header + "\n0,ok,0,1.5,0.1,0.2,1.2,3,100,0.5,"
                          "5012.25,1.75,0,\n1,lost,0.033,2,0.1,0.2,1.7,4,9,31,nan,nan,2,"
                          "forearm: 9 observation points\n")
        table = mimic_csv.read_stats(path)
        self.assertEqual(list(table["status"]), ["ok", "lost"])
        self.assertEqual(list(table["dropped"]), [0, 2])
        self.assertTrue(math.isnan(table["latency_ms"][1]))
        self.assertEqual(table["message"][1], "forearm: 9 observation points")

    def test_command_line(self):
        good = self.write("joints.csv", GOOD_JOINTS)
        bad = self.write("poses.csv", "frame,link,tx\n")
        self.assertEqual(mimic_csv.main([good]), 0)
        self.assertEqual(mimic_csv.main([good, bad]), 1)


def main() -> int:
    global TMP_ROOT
    parser = argparse.ArgumentParser(description="Unit tests of mimic_csv.py.",
                                     epilog="Further arguments go to unittest.")
    parser.add_argument("--tmp", metavar="DIR", help="where to write the fixture files")
    args, rest = parser.parse_known_args()
    if args.tmp:
        os.makedirs(args.tmp, exist_ok=True)
        TMP_ROOT = args.tmp
    program = unittest.main(argv=[sys.argv[0]] + rest, exit=False)
    result = program.result
    if result.wasSuccessful():
        if getattr(MimicCsvTest, "dir", None):
            shutil.rmtree(MimicCsvTest.dir, ignore_errors=True)
    return 0 if result.wasSuccessful() and result.testsRun > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
