"""mimic as a user installs it: `cmake --install` into a temporary prefix,
then, from an empty folder and with nothing of the source tree in reach,
the installed commands generate, track, score and draw Robonaut 2 from the
installed data; another project builds and runs against the installed
library through find_package(mimic); and CPack's .deb packages hold the
same files with the Debian dependencies mimic needs at run time.
"""

import glob
import os
import re
import sys

import pytest

import harness
from harness import output

COMMANDS = ("mimic-synth", "mimic-track", "mimic-robot", "mimic-calibrate")
SCRIPTS = tuple(f"python/{name}.py" for name in ("check_sequence", "evaluate", "mimic_csv", "plot",
                                                 "report", "timing"))


def run(command, cwd=None, timeout=300):
    # Without MIMIC_DATA_DIR: the commands must find the installed data themselves.
    env = {key: value for key, value in os.environ.items() if key != "MIMIC_DATA_DIR"}
    return harness.run(*command, cwd=cwd, env=env, timeout=timeout)


@pytest.fixture(scope="module")
def prefix(cmake, build_dir, tmp_path_factory):
    """A temporary prefix that cmake --install filled from the build folder."""
    prefix = os.path.join(tmp_path_factory.mktemp("install"), "prefix")
    result = run([cmake, "--install", build_dir, "--prefix", prefix])
    if result.returncode != 0:
        raise AssertionError("cmake --install failed" + output(result))
    return prefix


class InstalledTest:
    @pytest.fixture(autouse=True)
    def given(self, prefix, cmake, cpack, build_dir, source_dir, tmp_path):
        """The installed prefix, the build's tools, and this test's own folder."""
        self.prefix = prefix
        self.data = os.path.join(prefix, "share", "mimic")
        self.cmake, self.cpack, self.build = cmake, cpack, build_dir
        self.consumer = os.path.join(source_dir, "tests", "install_consumer")
        self.tmp_path = str(tmp_path)

    def empty_folder(self, name):
        folder = os.path.join(self.tmp_path, name)
        os.makedirs(folder)
        return folder

    def test_layout(self):
        for command in COMMANDS:
            path = os.path.join(self.prefix, "bin", command)
            assert os.access(path, os.X_OK), path
        for name in ("scenarios/seed_arm.yaml", "models/right_arm.yaml",
                     "cameras/seed_640x480.yaml", "textures/fur.jpg", "csv_columns.txt",
                     "robots/mini_arm.urdf", "robots/r2/r2.urdf.xml", "robots/r2/NOTICE.md",
                     "robots/r2/meshes/Right_Palm.dae", *SCRIPTS,
                     "python/mimic_analysis/__init__.py", "python/mimic_analysis/csv_files.py"):
            assert os.path.isfile(os.path.join(self.data, name)), name
        assert not os.path.exists(os.path.join(self.data, "readme")), \
            "the README's pictures are not data"
        assert os.path.isfile(os.path.join(self.prefix, "include", "mimic", "core", "camera.h"))
        assert os.path.isfile(os.path.join(self.prefix, "include", "mimic",
                                           "csv_columns.h"))
        for module in ("core", "model", "tracking", "io", "calibration", "synthetic", "ui",
                       "robot", "teleop", "commands"):
            assert len(glob.glob(os.path.join(self.prefix, "lib*", "**", f"libmimic_{module}.a"),
                                 recursive=True)) == 1, module
        assert len(glob.glob(os.path.join(self.prefix, "lib*", "**", "mimicConfig.cmake"),
                             recursive=True)) == 1

    def test_commands_track_from_an_empty_folder(self):
        folder = self.empty_folder("commands")
        bin_dir = os.path.join(self.prefix, "bin")
        for command in COMMANDS:
            version = run([os.path.join(bin_dir, command), "--version"], cwd=folder)
            assert version.returncode == 0, output(version)
            assert f"(data: {self.data})" in version.stdout, command

        synth = run([os.path.join(bin_dir, "mimic-synth"),
                     os.path.join(self.data, "scenarios", "seed_arm.yaml"), "-o", "x",
                     "--frames", "30", "--quiet"], cwd=folder)
        assert synth.returncode == 0, output(synth)
        # Bundled robots by name, found in the installed data.
        track = run([os.path.join(bin_dir, "mimic-track"), "x", "-o", "y", "--quiet",
                     "--robot", "r2"], cwd=folder)
        assert track.returncode == 0, output(track)
        for name in ("joints.csv", "stats.csv", "robot_joints.csv"):
            assert os.path.isfile(os.path.join(folder, "y", name)), name
        evaluate = run([sys.executable, os.path.join(self.data, "python", "evaluate.py"), "y",
                        "--truth", "x", "--max-lost", "0", "--max-mean", "all=1.0"], cwd=folder)
        assert evaluate.returncode == 0, output(evaluate)
        assert "wrist" in evaluate.stdout
        # The other installed scripts find their package and share/mimic/csv_columns.txt too.
        checked = run([sys.executable, os.path.join(self.data, "python", "check_sequence.py"),
                       "x", "--expect-frames", "30"], cwd=folder)
        assert checked.returncode == 0, output(checked)
        validated = run([sys.executable, os.path.join(self.data, "python", "mimic_csv.py"),
                         "y/joints.csv", "y/stats.csv"], cwd=folder)
        assert validated.returncode == 0, output(validated)
        # mimic-robot's default robot is the installed Robonaut 2.
        robot = run([os.path.join(bin_dir, "mimic-robot"), "--csv", "y/robot_joints.csv",
                     "-o", "views/", "--max-frames", "2", "--size", "160x160"], cwd=folder)
        assert robot.returncode == 0, output(robot)
        assert len(glob.glob(os.path.join(folder, "views", "*.png"))) == 2, output(robot)
        # A bundled scenario by name.
        stats = run([os.path.join(bin_dir, "mimic-synth"), "seed_arm", "--stats-only"],
                    cwd=folder)
        assert stats.returncode == 0, output(stats)
        assert "wrist" in stats.stdout

    def test_another_project_builds_against_it(self):
        build = os.path.join(self.tmp_path, "consumer-build")
        configure = run([self.cmake, "-S", self.consumer, "-B", build,
                         f"-DCMAKE_PREFIX_PATH={self.prefix}", "-DCMAKE_BUILD_TYPE=Release"])
        assert configure.returncode == 0, output(configure)
        compiled = run([self.cmake, "--build", build], timeout=600)
        assert compiled.returncode == 0, output(compiled)
        consumer = run([os.path.join(build, "mimic_consumer")], cwd=self.empty_folder("consumer"))
        assert consumer.returncode == 0, output(consumer)
        # seed_640x480: f = 654.5 px, centre (319.5, 239.5); R2 has 15 joints or more.
        assert re.search(r"^consumer: fx 654\.5 pixel 384\.95 239\.50 links 2 joints 3 "
                         r"robot joints \d+ frame,joint,x,y,z", consumer.stdout)

    def test_debian_packages(self):
        out = os.path.join(self.tmp_path, "deb")
        packed = run([self.cpack, "-G", "DEB", "--config",
                      os.path.join(self.build, "CPackConfig.cmake"), "-B", out], timeout=600)
        assert packed.returncode == 0, output(packed)
        runtime = glob.glob(os.path.join(out, "mimic_*.deb"))
        dev = glob.glob(os.path.join(out, "mimic-dev_*.deb"))
        assert (len(runtime), len(dev)) == (1, 1), os.listdir(out)

        def field(deb, name):
            result = run(["dpkg-deb", "--field", deb, name])
            assert result.returncode == 0, output(result)
            return result.stdout

        depends = field(runtime[0], "Depends")
        for package in ("libopencv-core", "libassimp", "liburdfdom-model",
                        "libv4l-0", "python3-numpy", "python3-matplotlib"):
            assert package in depends
        assert "libceres-dev" in field(dev[0], "Depends")

        root = os.path.join(out, "root")
        for deb in runtime + dev:
            unpacked = run(["dpkg-deb", "-x", deb, root])
            assert unpacked.returncode == 0, output(unpacked)
        for command in COMMANDS:
            assert os.access(os.path.join(root, "usr", "bin", command), os.X_OK)
        assert os.path.isfile(os.path.join(root, "usr", "include", "mimic", "tracking", "tracker.h"))
        # The unpacked commands find the data unpacked beside them.
        version = run([os.path.join(root, "usr", "bin", "mimic-robot"), "--version"])
        assert f"(data: {os.path.join(root, 'usr', 'share', 'mimic')})" in version.stdout, \
            output(version)

