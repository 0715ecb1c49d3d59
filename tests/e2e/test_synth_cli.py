"""Command-line tests of mimic-synth: output, determinism, errors, folder safety.

Bad inputs are copies of data/scenarios/seed_arm.yaml (paths made absolute)
with one field altered, written into the test's own folder (tmp_path).
"""

import filecmp
import io
import os
import re
import shutil

import numpy as np
import pytest

from harness import assert_one_line_error, case, output, replace_once, run, write_text
from mimic_analysis import csv_files, sequence, yaml_files

PROGRAM = "mimic-synth"
FRAMES = "3"  # one short run takes about a second


def printed_maxima(stdout):
    """joint -> (cm, px) from mimic-synth's displacement table."""
    lines = stdout.splitlines()
    start = lines.index("largest frame-to-frame displacement:")
    if not re.match(r"\s+joint\s+3-D \(cm\)\s+image \(px\)\s*$", lines[start + 1]):
        raise AssertionError(f"unexpected table header {lines[start + 1]!r}")
    table = {}
    for line in lines[start + 2:]:
        fields = line.split()
        if len(fields) != 3 or not line.startswith("  "):
            break
        table[fields[0]] = (float(fields[1]), float(fields[2]))
    return table


def tree(folder):
    """Relative paths of every file and folder under `folder`."""
    paths = set()
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            paths.add(os.path.relpath(os.path.join(root, name), folder))
    return paths


def snapshot(folder):
    """Every file's bytes under `folder`, to show that it was left untouched."""
    content = {}
    for path in sorted(tree(folder)):
        full = os.path.join(folder, path)
        if os.path.isfile(full):
            with open(full, "rb") as stream:
                content[path] = stream.read()
        else:
            content[path] = None
    return content


@pytest.fixture(scope="module")
def short_sequence(mimic_synth, data_dir, tmp_path_factory):
    """One short sequence from the real scenario file, shared by the read-only
    tests: (its folder, mimic-synth's finished process)."""
    folder = os.path.join(tmp_path_factory.mktemp("short"), "seed_arm")
    scenario = os.path.join(data_dir, "scenarios", "seed_arm.yaml")
    return folder, run(mimic_synth, scenario, "-o", folder, "--frames", FRAMES)


class SynthCliTest:
    @pytest.fixture(autouse=True)
    def given(self, mimic_synth, data_dir, short_sequence, tmp_path):
        """mimic-synth, the data, the short sequence and this test's own folder."""
        self.synth, self.data = mimic_synth, data_dir
        self.scenario = os.path.join(data_dir, "scenarios", "seed_arm.yaml")
        self.short, self.short_run = short_sequence
        self.tmp_path = str(tmp_path)

    def run(self, *args, cwd=None):
        return run(self.synth, *args, cwd=cwd)

    def case_dir(self):
        return self.tmp_path

    def write(self, name, text):
        return write_text(os.path.join(self.tmp_path, name), text)

    def scenario_text(self, name="seed_arm.yaml"):
        """The scenario file with its relative paths made absolute under --data, so a
        copy elsewhere still finds the model, camera and textures."""
        with open(os.path.join(self.data, "scenarios", name), encoding="utf-8") as stream:
            text = stream.read()
        text = re.sub(r"(?<=[\s:])\.\./", self.data.rstrip("/") + "/", text)
        assert "../" not in text
        return text

    def data_text(self, *parts):
        with open(os.path.join(self.data, *parts), encoding="utf-8") as stream:
            return stream.read()

    def leftovers(self, out):
        parent, base = os.path.split(out)
        return [name for name in os.listdir(parent)
                if name.startswith(base + ".partial-") or name.startswith(base + ".old-")]

    def assert_succeeded(self, result):
        assert result.returncode == 0, output(result)
        assert result.stderr == ""

    def assert_no_output(self, out):
        assert not os.path.exists(out), f"{out} exists after a failed run"
        assert self.leftovers(out) == []

    def assert_bad_input(self, scenario, *fragments):
        out = os.path.join(self.case_dir(), "seq")
        result = self.run(scenario, "-o", out, "--frames", FRAMES)
        assert_one_line_error(result, PROGRAM, *fragments)
        self.assert_no_output(out)

    def assert_sequence_ok(self, folder, frames):
        report = sequence.check_sequence(folder, expect_frames=frames, out=io.StringIO())
        assert report.failures == [], f"check_sequence on {folder}"

    # ---- a good run ---------------------------------------------------------

    def test_help(self):
        result = self.run("--help")
        self.assert_succeeded(result)
        assert "usage: mimic-synth SCENARIO -o DIR" in result.stdout

    def test_short_sequence_is_complete(self):
        self.assert_succeeded(self.short_run)
        self.assert_sequence_ok(self.short, int(FRAMES))
        assert self.leftovers(self.short) == []
        track = csv_files.read_joints(os.path.join(self.short, "ground_truth", "joints.csv"))
        assert list(track.positions) == ["shoulder", "elbow", "wrist"]

    def test_printed_maxima_match_the_ground_truth(self):
        self.assert_succeeded(self.short_run)
        printed = printed_maxima(self.short_run.stdout)
        track = csv_files.read_joints(os.path.join(self.short, "ground_truth", "joints.csv"))
        uv = {j: np.column_stack([c["u"], c["v"]]) for j, c in track.columns.items()}
        computed = sequence.displacement_maxima(track, uv)
        assert list(printed) == list(computed)
        for joint, (cm, px) in computed.items():
            # Printed with three decimals.
            assert abs(printed[joint][0] - cm) <= 6e-4, joint
            assert abs(printed[joint][1] - px) <= 6e-4, joint

    def test_printed_percentiles_match_the_ground_truth(self):
        self.assert_succeeded(self.short_run)
        lines = self.short_run.stdout.splitlines()
        start = lines.index("median and 95th percentile of the frame-to-frame displacement:")
        assert lines[start + 1].split() == ["joint", "median", "cm", "p95", "cm", "median", "px",
                                            "p95", "px"]
        track = csv_files.read_joints(os.path.join(self.short, "ground_truth", "joints.csv"))
        for line, (joint, xyz) in zip(lines[start + 2:], track.positions.items()):
            fields = line.split()
            assert fields[0] == joint
            step_cm = np.linalg.norm(np.diff(xyz, axis=0), axis=1) * 100
            uv = np.column_stack([track.columns[joint]["u"], track.columns[joint]["v"]])
            step_px = np.linalg.norm(np.diff(uv, axis=0), axis=1)
            expected = [np.percentile(step_cm, 50), np.percentile(step_cm, 95),
                        np.percentile(step_px, 50), np.percentile(step_px, 95)]
            for printed, value in zip(fields[1:], expected):
                assert abs(float(printed) - value) <= 6e-4, (joint, printed, value)

    def test_stats_only_renders_nothing(self):
        self.assert_succeeded(self.short_run)
        cwd = self.case_dir()
        result = self.run(self.scenario, "--stats-only", "--frames", FRAMES, cwd=cwd)
        self.assert_succeeded(result)
        assert os.listdir(cwd) == []
        assert printed_maxima(result.stdout) == printed_maxima(self.short_run.stdout)

    def test_quiet_prints_nothing(self):
        out = os.path.join(self.case_dir(), "seq")
        result = self.run(self.scenario, "-o", out, "--frames", "1", "--quiet")
        self.assert_succeeded(result)
        assert result.stdout == ""
        self.assert_sequence_ok(out, 1)

    def test_same_seed_gives_identical_files(self):
        self.assert_succeeded(self.short_run)
        again = os.path.join(self.case_dir(), "seed_arm")
        self.assert_succeeded(self.run(self.scenario, "-o", again, "--frames", FRAMES))
        assert tree(again) == tree(self.short)
        for path in sorted(tree(self.short)):
            if os.path.isfile(os.path.join(self.short, path)):
                assert filecmp.cmp(os.path.join(self.short, path),
                                   os.path.join(again, path), shallow=False), \
                    f"{path} differs between two identical runs"

    def test_seed_changes_the_noise_only(self):
        folder = self.case_dir()
        runs = {}
        for seed, noise in (("1", "2"), ("2", "2"), ("1", "0"), ("2", "0")):
            out = os.path.join(folder, f"seed{seed}_noise{noise}")
            self.assert_succeeded(self.run(self.scenario, "-o", out, "--frames", FRAMES,
                                           "--seed", seed, "--noise", noise))
            runs[seed, noise] = out
        frames = [f"frames/{k:06d}.png" for k in range(int(FRAMES))]
        truth = ["ground_truth/joints.csv", "ground_truth/poses.csv", "ground_truth/motion.csv"]

        def same(a, b, path):
            return filecmp.cmp(os.path.join(a, path), os.path.join(b, path), shallow=False)

        for path in frames:
            assert not same(runs["1", "2"], runs["2", "2"], path), \
                f"{path}: the same with --seed 1 and --seed 2 at --noise 2"
            assert same(runs["1", "0"], runs["2", "0"], path), \
                f"{path}: the seed changed a noise-free frame"
            assert not same(runs["1", "0"], runs["1", "2"], path), \
                f"{path}: --noise 2 changed nothing"
        for path in truth:
            assert same(runs["1", "2"], runs["2", "2"], path), \
                f"{path}: the seed changed the ground truth"
        meta = yaml_files.load(os.path.join(runs["2", "2"], "sequence.yaml"))
        assert (meta["seed"], meta["noise_sigma"]) == (2, 2)

    # ---- bad input: exit 1, one line naming file and field, nothing left -----

    def test_missing_scenario(self):
        missing = os.path.join(self.case_dir(), "no_such_scenario.yaml")
        self.assert_bad_input(missing, missing, "no such file")

    def test_malformed_yaml(self):
        text = replace_once(self.scenario_text(), r"^frames: 400$", "frames: [ 400\nfps: { 30")
        path = self.write("malformed.yaml", text)
        self.assert_bad_input(path, path, "YAML")
        # A parse error has no field; the line where parsing stopped stands in for it.
        result = self.run(path, "-o", os.path.join(self.case_dir(), "seq"))
        assert re.search(r"\d", result.stderr.split(path, 1)[1]), "the message gives no line number"

    def test_missing_texture(self):
        missing = os.path.join(self.case_dir(), "no_such_texture.jpg")
        text = replace_once(self.scenario_text(), r"texture: \S+/fabric_floral\.jpg",
                            "texture: " + missing)
        path = self.write("missing_texture.yaml", text)
        self.assert_bad_input(path, path, "appearance[0].texture", missing)

    def model_scenario(self, model_text, model_name):
        model = self.write(model_name, model_text)
        text = replace_once(self.scenario_text(), r"^model: .*$", "model: " + model)
        return model, self.write("scenario.yaml", text)

    def test_unknown_parent(self):
        text = replace_once(self.data_text("models", "right_arm.yaml"), r"parent: upper_arm$",
                            "parent: collar_bone")
        model, scenario = self.model_scenario(text, "unknown_parent.yaml")
        self.assert_bad_input(scenario, model, "links[1].parent", "collar_bone")

    def test_parent_cycle(self):
        # upper_arm is the root; forearm hangs on hand, hand on forearm.
        text = replace_once(self.data_text("models", "right_arm_hand.yaml"),
                            r"^(\s+)parent: upper_arm$", r"\1parent: hand")
        model, scenario = self.model_scenario(text, "cycle.yaml")
        self.assert_bad_input(scenario, model, re.compile(r"links\[[12]\]\.parent"), "cycle")

    def test_zero_length_link(self):
        text = replace_once(self.data_text("models", "right_arm.yaml"), r"length: 0\.26$",
                            "length: 0.0")
        model, scenario = self.model_scenario(text, "zero_length.yaml")
        self.assert_bad_input(scenario, model, "links[1].length")

    def test_missing_mesh_file(self):
        missing = os.path.join(self.case_dir(), "no_such_mesh.obj")
        text = replace_once(self.data_text("models", "right_arm.yaml"),
                            r"mesh: \{ primitive: capsule, radius_proximal: 0\.038.*$",
                            f"mesh: {{ file: \"{missing}\", scale: 1.0 }}")
        model, scenario = self.model_scenario(text, "missing_mesh.yaml")
        self.assert_bad_input(scenario, model, "links[1].mesh.file", missing)

    def test_camera_without_camera_matrix(self):
        text = replace_once(self.data_text("cameras", "seed_640x480.yaml"),
                            r"^camera_matrix: !!opencv-matrix\n(?:[ \t]+.*\n)+", "")
        camera = self.write("no_matrix.yaml", text)
        scenario = self.write("scenario.yaml", replace_once(self.scenario_text(), r"^camera: .*$",
                                                            "camera: " + camera))
        self.assert_bad_input(scenario, camera, "camera_matrix")

    def test_negative_noise_sigma(self):
        text = replace_once(self.scenario_text(), r"^noise_sigma: 0\.5$", "noise_sigma: -1.0")
        path = self.write("negative_noise.yaml", text)
        self.assert_bad_input(path, path, "noise_sigma")

    # ---- usage errors: exit 2 -----------------------------------------------

    def test_usage_errors(self):
        out = os.path.join(self.case_dir(), "seq")
        cases = {
            "unknown option": ([self.scenario, "-o", out, "--bogus"], "unknown option --bogus"),
            "no output": ([self.scenario], "-o DIR"),
            "no scenario": (["-o", out], "no scenario"),
            "zero frames": ([self.scenario, "-o", out, "--frames", "0"], "--frames"),
            "negative noise": ([self.scenario, "-o", out, "--noise", "-1"], "--noise"),
            "bad seed": ([self.scenario, "-o", out, "--seed", "x"], "--seed"),
        }
        for name, (args, fragment) in cases.items():
            with case(name):
                result = self.run(*args)
                assert result.returncode == 2, result.stderr
                assert fragment in result.stderr
                assert "usage: mimic-synth" in result.stderr
                assert result.stdout == ""
                self.assert_no_output(out)

    # ---- the output folder --------------------------------------------------

    def test_refuses_to_replace_other_folders(self):
        folder = self.case_dir()
        other = os.path.join(folder, "not_a_sequence")
        os.makedirs(os.path.join(other, "frames"))  # frames/ alone is not a sequence
        with open(os.path.join(other, "precious.txt"), "w", encoding="utf-8") as stream:
            stream.write("keep me\n")
        before = snapshot(other)
        result = self.run(self.scenario, "-o", other, "--frames", FRAMES)
        assert_one_line_error(result, PROGRAM, other, "not a sequence folder")
        assert snapshot(other) == before
        assert self.leftovers(other) == []

        a_file = os.path.join(folder, "a_file")
        with open(a_file, "w", encoding="utf-8") as stream:
            stream.write("keep me too\n")
        result = self.run(self.scenario, "-o", a_file, "--frames", FRAMES)
        assert_one_line_error(result, PROGRAM, a_file)
        with open(a_file, encoding="utf-8") as stream:
            assert stream.read() == "keep me too\n"
        assert self.leftovers(a_file) == []

    def test_replaces_an_existing_sequence(self):
        out = os.path.join(self.case_dir(), "seq")
        self.assert_succeeded(self.run(self.scenario, "-o", out, "--frames", "2"))
        with open(os.path.join(out, "stale.txt"), "w", encoding="utf-8") as stream:
            stream.write("from the old run\n")
        self.assert_succeeded(self.run(self.scenario, "-o", out, "--frames", FRAMES, "--seed", "5"))
        assert not os.path.exists(os.path.join(out, "stale.txt")), "the old folder was merged into"
        assert yaml_files.load(os.path.join(out, "sequence.yaml"))["seed"] == 5
        self.assert_sequence_ok(out, int(FRAMES))
        assert self.leftovers(out) == []

    def test_output_with_trailing_slash(self):
        # What shell completion gives for a folder; must mean the same folder.
        out = os.path.join(self.case_dir(), "seq")
        for attempt in ("new", "replace"):
            with case(attempt):
                self.assert_succeeded(self.run(self.scenario, "-o", out + "/", "--frames", "1"))
                self.assert_sequence_ok(out, 1)
                assert os.listdir(self.case_dir()) == ["seq"]
                assert sorted(n for n in os.listdir(out) if n.startswith(".")) == []

    def test_failure_keeps_an_existing_sequence(self):
        # A run that fails must not destroy the previous good sequence.
        out = os.path.join(self.case_dir(), "seq")
        self.assert_succeeded(self.run(self.scenario, "-o", out, "--frames", "2"))
        before = snapshot(out)
        text = replace_once(self.scenario_text(), r"^noise_sigma: 0\.5$", "noise_sigma: -1.0")
        result = self.run(self.write("bad.yaml", text), "-o", out, "--frames", "2")
        assert_one_line_error(result, PROGRAM, "noise_sigma")
        assert snapshot(out) == before
        assert self.leftovers(out) == []

    # ---- check_sequence.py itself notices damage --------------------------------

    def damaged_copy(self, name):
        self.assert_succeeded(self.short_run)
        copy = os.path.join(self.case_dir(), name)
        shutil.copytree(self.short, copy)
        return copy

    def assert_check_fails(self, folder, fragment):
        report = sequence.check_sequence(folder, out=io.StringIO())
        assert any(fragment in failure for failure in report.failures), \
            f"no failure mentioning {fragment!r}: {report.failures}"

    def test_check_sequence_notices_damage(self):
        copy = self.damaged_copy("missing_frame")
        os.remove(os.path.join(copy, "frames", "000001.png"))
        self.assert_check_fails(copy, "000001.png")

        copy = self.damaged_copy("truncated_frame")
        path = os.path.join(copy, "frames", "000002.png")
        with open(path, "r+b") as stream:
            stream.truncate(os.path.getsize(path) // 2)
        self.assert_check_fails(copy, "truncated")

        copy = self.damaged_copy("wrong_size")
        camera = os.path.join(copy, "camera.yaml")
        with open(camera, encoding="utf-8") as stream:
            text = stream.read()
        with open(camera, "w", encoding="utf-8") as stream:
            stream.write(replace_once(text, r"^image_width: 640$", "image_width: 320"))
        self.assert_check_fails(copy, "camera.yaml says 320x480")

        copy = self.damaged_copy("wrong_uv")
        joints = os.path.join(copy, "ground_truth", "joints.csv")
        with open(joints, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
        fields = lines[2].split(",")
        fields[5] = str(float(fields[5]) + 0.01)
        lines[2] = ",".join(fields)
        with open(joints, "w", encoding="utf-8") as stream:
            stream.write("\n".join(lines) + "\n")
        self.assert_check_fails(copy, "u,v off the projection")

        copy = self.damaged_copy("nan")
        poses = os.path.join(copy, "ground_truth", "poses.csv")
        with open(poses, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
        lines[1] = ",".join(lines[1].split(",")[:2] + ["nan"] * 6)
        with open(poses, "w", encoding="utf-8") as stream:
            stream.write("\n".join(lines) + "\n")
        self.assert_check_fails(copy, "column 'tx'")

        copy = self.damaged_copy("expectation")
        report = sequence.check_sequence(copy, expect_frames=4,
                                         expect_max={"wrist": (100.0, 1.0)},
                                         out=io.StringIO())
        assert len([f for f in report.failures if "wrist" in f]) == 2, report.failures
        assert any("expected 4" in f for f in report.failures), report.failures

