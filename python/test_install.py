#!/usr/bin/python3
"""mimic as a user installs it: `cmake --install` into a temporary prefix,
then, from an empty folder and with nothing of the source tree in reach,
the installed commands generate, track, score and draw Robonaut 2 from the
installed data; another project builds and runs against the installed
library through find_package(mimic); and CPack's .deb packages hold the
same files with the Debian dependencies mimic needs at run time.

  test_install.py --build build --cmake cmake --cpack cpack \\
      --consumer tests/install_consumer --tmp build/tests/tmp/install
"""

import argparse
import glob
import os
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output  # noqa: E402

ARGS = None
COMMANDS = ("mimic-synth", "mimic-track", "mimic-robot", "mimic-calibrate")


def run(command, cwd=None, timeout=300):
    # Without MIMIC_DATA_DIR: the commands must find the installed data themselves.
    env = {key: value for key, value in os.environ.items() if key != "MIMIC_DATA_DIR"}
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


class Installed(unittest.TestCase):
    prefix = None

    @classmethod
    def setUpClass(cls):
        cls.prefix = os.path.join(cli_testing.WORK, "prefix")
        result = run([ARGS.cmake, "--install", ARGS.build, "--prefix", cls.prefix])
        if result.returncode != 0:
            raise AssertionError("cmake --install failed" + output(result))
        cls.data = os.path.join(cls.prefix, "share", "mimic")

    def empty_folder(self, name):
        folder = os.path.join(cli_testing.WORK, name)
        os.makedirs(folder)
        return folder

    def test_layout(self):
        for command in COMMANDS:
            path = os.path.join(self.prefix, "bin", command)
            self.assertTrue(os.access(path, os.X_OK), path)
        for name in ("scenarios/seed_arm.yaml", "models/right_arm.yaml",
                     "cameras/seed_640x480.yaml", "textures/fur.jpg", "csv_columns.txt",
                     "robots/mini_arm.urdf", "robots/r2/r2.urdf.xml", "robots/r2/NOTICE.md",
                     "robots/r2/meshes/Right_Palm.dae", "python/evaluate.py",
                     "python/mimic_csv.py"):
            self.assertTrue(os.path.isfile(os.path.join(self.data, name)), name)
        self.assertFalse(os.path.exists(os.path.join(self.data, "readme")),
                         "the README's pictures are not data")
        self.assertTrue(os.path.isfile(os.path.join(self.prefix, "include", "mimic", "camera.h")))
        self.assertTrue(os.path.isfile(os.path.join(self.prefix, "include", "mimic",
                                                    "csv_columns.h")))
        self.assertEqual(len(glob.glob(os.path.join(self.prefix, "lib*", "**", "libmimic.a"),
                                       recursive=True)), 1)
        self.assertEqual(len(glob.glob(os.path.join(self.prefix, "lib*", "**", "mimicConfig.cmake"),
                                       recursive=True)), 1)

    def test_commands_track_from_an_empty_folder(self):
        folder = self.empty_folder("commands")
        bin_dir = os.path.join(self.prefix, "bin")
        for command in COMMANDS:
            version = run([os.path.join(bin_dir, command), "--version"], cwd=folder)
            self.assertEqual(version.returncode, 0, output(version))
            self.assertIn(f"(data: {self.data})", version.stdout, command)

        synth = run([os.path.join(bin_dir, "mimic-synth"),
                     os.path.join(self.data, "scenarios", "seed_arm.yaml"), "-o", "x",
                     "--frames", "30", "--quiet"], cwd=folder)
        self.assertEqual(synth.returncode, 0, output(synth))
        # Bundled robots by name, found in the installed data.
        track = run([os.path.join(bin_dir, "mimic-track"), "x", "-o", "y", "--quiet",
                     "--robot", "r2"], cwd=folder)
        self.assertEqual(track.returncode, 0, output(track))
        for name in ("joints.csv", "stats.csv", "robot_joints.csv"):
            self.assertTrue(os.path.isfile(os.path.join(folder, "y", name)), name)
        evaluate = run([sys.executable, os.path.join(self.data, "python", "evaluate.py"), "y",
                        "--truth", "x", "--max-lost", "0", "--max-mean", "all=1.0"], cwd=folder)
        self.assertEqual(evaluate.returncode, 0, output(evaluate))
        self.assertIn("wrist", evaluate.stdout)
        # mimic-robot's default robot is the installed Robonaut 2.
        robot = run([os.path.join(bin_dir, "mimic-robot"), "--csv", "y/robot_joints.csv",
                     "-o", "views/", "--max-frames", "2", "--size", "160x160"], cwd=folder)
        self.assertEqual(robot.returncode, 0, output(robot))
        self.assertEqual(len(glob.glob(os.path.join(folder, "views", "*.png"))), 2, output(robot))
        # A bundled scenario by name.
        stats = run([os.path.join(bin_dir, "mimic-synth"), "seed_arm", "--stats-only"],
                    cwd=folder)
        self.assertEqual(stats.returncode, 0, output(stats))
        self.assertIn("wrist", stats.stdout)

    def test_another_project_builds_against_it(self):
        build = os.path.join(cli_testing.WORK, "consumer-build")
        configure = run([ARGS.cmake, "-S", ARGS.consumer, "-B", build,
                         f"-DCMAKE_PREFIX_PATH={self.prefix}", "-DCMAKE_BUILD_TYPE=Release"])
        self.assertEqual(configure.returncode, 0, output(configure))
        compiled = run([ARGS.cmake, "--build", build], timeout=600)
        self.assertEqual(compiled.returncode, 0, output(compiled))
        consumer = run([os.path.join(build, "mimic_consumer")], cwd=self.empty_folder("consumer"))
        self.assertEqual(consumer.returncode, 0, output(consumer))
        # seed_640x480: f = 654.5 px, centre (319.5, 239.5); R2 has 15 joints or more.
        self.assertRegex(consumer.stdout,
                         r"^consumer: fx 654\.5 pixel 384\.95 239\.50 links 2 joints 3 "
                         r"robot joints \d+ frame,joint,x,y,z")

    def test_debian_packages(self):
        out = os.path.join(cli_testing.WORK, "deb")
        packed = run([ARGS.cpack, "-G", "DEB", "--config",
                      os.path.join(ARGS.build, "CPackConfig.cmake"), "-B", out], timeout=600)
        self.assertEqual(packed.returncode, 0, output(packed))
        runtime = glob.glob(os.path.join(out, "mimic_*.deb"))
        dev = glob.glob(os.path.join(out, "mimic-dev_*.deb"))
        self.assertEqual((len(runtime), len(dev)), (1, 1), os.listdir(out))

        def field(deb, name):
            result = run(["dpkg-deb", "--field", deb, name])
            self.assertEqual(result.returncode, 0, output(result))
            return result.stdout

        depends = field(runtime[0], "Depends")
        for package in ("libopencv-core", "libassimp", "liburdfdom-model",
                        "libv4l-0", "python3-numpy", "python3-matplotlib"):
            self.assertIn(package, depends)
        self.assertIn("libceres-dev", field(dev[0], "Depends"))

        root = os.path.join(out, "root")
        for deb in runtime + dev:
            unpacked = run(["dpkg-deb", "-x", deb, root])
            self.assertEqual(unpacked.returncode, 0, output(unpacked))
        for command in COMMANDS:
            self.assertTrue(os.access(os.path.join(root, "usr", "bin", command), os.X_OK))
        self.assertTrue(os.path.isfile(os.path.join(root, "usr", "include", "mimic", "tracker.h")))
        # The unpacked commands find the data unpacked beside them.
        version = run([os.path.join(root, "usr", "bin", "mimic-robot"), "--version"])
        self.assertIn(f"(data: {os.path.join(root, 'usr', 'share', 'mimic')})", version.stdout,
                      output(version))


def main():
    global ARGS
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", required=True, help="the configured and built build folder")
    parser.add_argument("--cmake", required=True)
    parser.add_argument("--cpack", required=True)
    parser.add_argument("--consumer", required=True, help="tests/install_consumer")
    parser.add_argument("--tmp", required=True)
    ARGS, rest = parser.parse_known_args()
    return cli_testing.run_unittests(cli_testing.make_work_dir(ARGS.tmp), rest)


if __name__ == "__main__":
    sys.exit(main())
