#!/usr/bin/python3
"""Command-line tests of mimic-synth: output, determinism, errors, folder safety.

  test_synth_cli.py --synth build/bin/mimic-synth --data data --tmp build/python/tmp/synth_cli
                    [unittest options, e.g. -v or a test name]

Bad inputs are copies of data/scenarios/seed_arm.yaml (paths made absolute)
with one field altered, written to a fresh folder under --tmp. That folder is
removed when every test passed and kept for inspection otherwise.
"""

import argparse
import filecmp
import io
import os
import re
import shutil
import subprocess
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import check_sequence  # noqa: E402
import cli_testing  # noqa: E402
from cli_testing import output, replace_once  # noqa: E402
import mimic_csv  # noqa: E402

SYNTH = DATA = WORK = None  # set by main()
TIMEOUT_S = 120  # one short (<= 3 frame) run takes about a second
FRAMES = "3"
ERROR_PREFIX = "mimic-synth: error: "


def run(*args, cwd=None):
    return subprocess.run([SYNTH, *map(str, args)], capture_output=True, text=True,
                          timeout=TIMEOUT_S, cwd=cwd)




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


class SynthCliTest(cli_testing.CaseFiles, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # One short sequence from the real scenario file, shared by the read-only tests.
        cls.scenario = os.path.join(DATA, "scenarios", "seed_arm.yaml")
        cls.short = os.path.join(WORK, "short", "seed_arm")
        cls.short_run = run(cls.scenario, "-o", cls.short, "--frames", FRAMES)

    def scenario_text(self, name="seed_arm.yaml"):
        """The scenario file with its relative paths made absolute under --data, so a
        copy elsewhere still finds the model, camera and textures."""
        with open(os.path.join(DATA, "scenarios", name), encoding="utf-8") as stream:
            text = stream.read()
        text = re.sub(r"(?<=[\s:])\.\./", DATA.rstrip("/") + "/", text)
        self.assertNotIn("../", text)
        return text

    def data_text(self, *parts):
        with open(os.path.join(DATA, *parts), encoding="utf-8") as stream:
            return stream.read()

    def leftovers(self, out):
        parent, base = os.path.split(out)
        return [name for name in os.listdir(parent)
                if name.startswith(base + ".partial-") or name.startswith(base + ".old-")]

    def assertSucceeded(self, result):
        self.assertEqual(result.returncode, 0, output(result))
        self.assertEqual(result.stderr, "")

    def assertNoOutput(self, out):
        self.assertFalse(os.path.exists(out), f"{out} exists after a failed run")
        self.assertEqual(self.leftovers(out), [])

    def assertOneLineError(self, result, *fragments):
        """Exit code 1 and a single stderr line naming the file and the field."""
        self.assertEqual(result.returncode, 1, output(result))
        self.assertTrue(result.stderr.startswith(ERROR_PREFIX), result.stderr)
        self.assertEqual(result.stderr.count("\n"), 1, f"not one line:\n{result.stderr}")
        self.assertTrue(result.stderr.endswith("\n"))
        for fragment in fragments:
            if isinstance(fragment, re.Pattern):
                self.assertRegex(result.stderr, fragment)
            else:
                self.assertIn(fragment, result.stderr)

    def assertBadInput(self, scenario, *fragments):
        out = os.path.join(self.case_dir(), "seq")
        result = run(scenario, "-o", out, "--frames", FRAMES)
        self.assertOneLineError(result, *fragments)
        self.assertNoOutput(out)

    def assertSequenceOk(self, folder, frames):
        report = check_sequence.check_sequence(folder, expect_frames=frames, out=io.StringIO())
        self.assertEqual(report.failures, [], f"check_sequence on {folder}")

    # ---- a good run ---------------------------------------------------------

    def test_help(self):
        result = run("--help")
        self.assertSucceeded(result)
        self.assertIn("usage: mimic-synth SCENARIO -o DIR", result.stdout)

    def test_short_sequence_is_complete(self):
        self.assertSucceeded(self.short_run)
        self.assertSequenceOk(self.short, int(FRAMES))
        self.assertEqual(self.leftovers(self.short), [])
        track = mimic_csv.read_joints(os.path.join(self.short, "ground_truth", "joints.csv"))
        self.assertEqual(list(track.positions), ["shoulder", "elbow", "wrist"])

    def test_printed_maxima_match_the_ground_truth(self):
        self.assertSucceeded(self.short_run)
        printed = printed_maxima(self.short_run.stdout)
        track = mimic_csv.read_joints(os.path.join(self.short, "ground_truth", "joints.csv"))
        uv = {j: np.column_stack([c["u"], c["v"]]) for j, c in track.columns.items()}
        computed = check_sequence.displacement_maxima(track, uv)
        self.assertEqual(list(printed), list(computed))
        for joint, (cm, px) in computed.items():
            # Printed with three decimals.
            self.assertAlmostEqual(printed[joint][0], cm, delta=6e-4, msg=joint)
            self.assertAlmostEqual(printed[joint][1], px, delta=6e-4, msg=joint)

    def test_stats_only_renders_nothing(self):
        self.assertSucceeded(self.short_run)
        cwd = self.case_dir()
        result = run(self.scenario, "--stats-only", "--frames", FRAMES, cwd=cwd)
        self.assertSucceeded(result)
        self.assertEqual(os.listdir(cwd), [])
        self.assertEqual(printed_maxima(result.stdout), printed_maxima(self.short_run.stdout))

    def test_quiet_prints_nothing(self):
        out = os.path.join(self.case_dir(), "seq")
        result = run(self.scenario, "-o", out, "--frames", "1", "--quiet")
        self.assertSucceeded(result)
        self.assertEqual(result.stdout, "")
        self.assertSequenceOk(out, 1)

    def test_same_seed_gives_identical_files(self):
        self.assertSucceeded(self.short_run)
        again = os.path.join(self.case_dir(), "seed_arm")
        self.assertSucceeded(run(self.scenario, "-o", again, "--frames", FRAMES))
        self.assertEqual(tree(again), tree(self.short))
        for path in sorted(tree(self.short)):
            if os.path.isfile(os.path.join(self.short, path)):
                self.assertTrue(filecmp.cmp(os.path.join(self.short, path),
                                            os.path.join(again, path), shallow=False),
                                f"{path} differs between two identical runs")

    def test_seed_changes_the_noise_only(self):
        folder = self.case_dir()
        runs = {}
        for seed, noise in (("1", "2"), ("2", "2"), ("1", "0"), ("2", "0")):
            out = os.path.join(folder, f"seed{seed}_noise{noise}")
            self.assertSucceeded(run(self.scenario, "-o", out, "--frames", FRAMES,
                                     "--seed", seed, "--noise", noise))
            runs[seed, noise] = out
        frames = [f"frames/{k:06d}.png" for k in range(int(FRAMES))]
        truth = ["ground_truth/joints.csv", "ground_truth/poses.csv", "ground_truth/motion.csv"]

        def same(a, b, path):
            return filecmp.cmp(os.path.join(a, path), os.path.join(b, path), shallow=False)

        for path in frames:
            self.assertFalse(same(runs["1", "2"], runs["2", "2"], path),
                             f"{path}: the same with --seed 1 and --seed 2 at --noise 2")
            self.assertTrue(same(runs["1", "0"], runs["2", "0"], path),
                            f"{path}: the seed changed a noise-free frame")
            self.assertFalse(same(runs["1", "0"], runs["1", "2"], path),
                             f"{path}: --noise 2 changed nothing")
        for path in truth:
            self.assertTrue(same(runs["1", "2"], runs["2", "2"], path),
                            f"{path}: the seed changed the ground truth")
        with open(os.path.join(runs["2", "2"], "sequence.yaml"), encoding="utf-8") as stream:
            meta = stream.read()
        self.assertRegex(meta, r"(?m)^seed: 2$")
        self.assertRegex(meta, r"(?m)^noise_sigma: 2")

    # ---- bad input: exit 1, one line naming file and field, nothing left -----

    def test_missing_scenario(self):
        missing = os.path.join(self.case_dir(), "no_such_scenario.yaml")
        self.assertBadInput(missing, missing, "no such file")

    def test_malformed_yaml(self):
        text = replace_once(self.scenario_text(), r"^frames: 400$", "frames: [ 400\nfps: { 30")
        path = self.write("malformed.yaml", text)
        self.assertBadInput(path, path, "YAML")
        # A parse error has no field; the line where parsing stopped stands in for it.
        result = run(path, "-o", os.path.join(self.case_dir(), "seq"))
        self.assertRegex(result.stderr.split(path, 1)[1], r"\d",
                         "the message gives no line number")

    def test_missing_texture(self):
        missing = os.path.join(self.case_dir(), "no_such_texture.jpg")
        text = replace_once(self.scenario_text(), r"texture: \S+/fabric_floral\.jpg",
                            "texture: " + missing)
        path = self.write("missing_texture.yaml", text)
        self.assertBadInput(path, path, "appearance[0].texture", missing)

    def model_scenario(self, model_text, model_name):
        model = self.write(model_name, model_text)
        text = replace_once(self.scenario_text(), r"^model: .*$", "model: " + model)
        return model, self.write("scenario.yaml", text)

    def test_unknown_parent(self):
        text = replace_once(self.data_text("models", "right_arm.yaml"), r"parent: upper_arm$",
                            "parent: collar_bone")
        model, scenario = self.model_scenario(text, "unknown_parent.yaml")
        self.assertBadInput(scenario, model, "links[1].parent", "collar_bone")

    def test_parent_cycle(self):
        # upper_arm is the root; forearm hangs on hand, hand on forearm.
        text = replace_once(self.data_text("models", "right_arm_hand.yaml"),
                            r"^(\s+)parent: upper_arm$", r"\1parent: hand")
        model, scenario = self.model_scenario(text, "cycle.yaml")
        self.assertBadInput(scenario, model, re.compile(r"links\[[12]\]\.parent"), "cycle")

    def test_zero_length_link(self):
        text = replace_once(self.data_text("models", "right_arm.yaml"), r"length: 0\.26$",
                            "length: 0.0")
        model, scenario = self.model_scenario(text, "zero_length.yaml")
        self.assertBadInput(scenario, model, "links[1].length")

    def test_missing_mesh_file(self):
        missing = os.path.join(self.case_dir(), "no_such_mesh.obj")
        text = replace_once(self.data_text("models", "right_arm.yaml"),
                            r"mesh: \{ primitive: capsule, radius_proximal: 0\.038.*$",
                            f"mesh: {{ file: \"{missing}\", scale: 1.0 }}")
        model, scenario = self.model_scenario(text, "missing_mesh.yaml")
        self.assertBadInput(scenario, model, "links[1].mesh.file", missing)

    def test_camera_without_camera_matrix(self):
        text = replace_once(self.data_text("cameras", "seed_640x480.yaml"),
                            r"^camera_matrix: !!opencv-matrix\n(?:[ \t]+.*\n)+", "")
        camera = self.write("no_matrix.yaml", text)
        scenario = self.write("scenario.yaml", replace_once(self.scenario_text(), r"^camera: .*$",
                                                            "camera: " + camera))
        self.assertBadInput(scenario, camera, "camera_matrix")

    def test_negative_noise_sigma(self):
        text = replace_once(self.scenario_text(), r"^noise_sigma: 0\.5$", "noise_sigma: -1.0")
        path = self.write("negative_noise.yaml", text)
        self.assertBadInput(path, path, "noise_sigma")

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
            with self.subTest(name):
                result = run(*args)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(fragment, result.stderr)
                self.assertIn("usage: mimic-synth", result.stderr)
                self.assertEqual(result.stdout, "")
                self.assertNoOutput(out)

    # ---- the output folder --------------------------------------------------

    def test_refuses_to_replace_other_folders(self):
        folder = self.case_dir()
        other = os.path.join(folder, "not_a_sequence")
        os.makedirs(os.path.join(other, "frames"))  # frames/ alone is not a sequence
        with open(os.path.join(other, "precious.txt"), "w", encoding="utf-8") as stream:
            stream.write("keep me\n")
        before = snapshot(other)
        result = run(self.scenario, "-o", other, "--frames", FRAMES)
        self.assertOneLineError(result, other, "not a sequence folder")
        self.assertEqual(snapshot(other), before)
        self.assertEqual(self.leftovers(other), [])

        a_file = os.path.join(folder, "a_file")
        with open(a_file, "w", encoding="utf-8") as stream:
            stream.write("keep me too\n")
        result = run(self.scenario, "-o", a_file, "--frames", FRAMES)
        self.assertOneLineError(result, a_file)
        with open(a_file, encoding="utf-8") as stream:
            self.assertEqual(stream.read(), "keep me too\n")
        self.assertEqual(self.leftovers(a_file), [])

    def test_replaces_an_existing_sequence(self):
        out = os.path.join(self.case_dir(), "seq")
        self.assertSucceeded(run(self.scenario, "-o", out, "--frames", "2"))
        with open(os.path.join(out, "stale.txt"), "w", encoding="utf-8") as stream:
            stream.write("from the old run\n")
        self.assertSucceeded(run(self.scenario, "-o", out, "--frames", FRAMES, "--seed", "5"))
        self.assertFalse(os.path.exists(os.path.join(out, "stale.txt")),
                         "the old folder was merged into")
        with open(os.path.join(out, "sequence.yaml"), encoding="utf-8") as stream:
            self.assertRegex(stream.read(), r"(?m)^seed: 5$")
        self.assertSequenceOk(out, int(FRAMES))
        self.assertEqual(self.leftovers(out), [])

    def test_output_with_trailing_slash(self):
        # What shell completion gives for a folder; must mean the same folder.
        out = os.path.join(self.case_dir(), "seq")
        for attempt in ("new", "replace"):
            with self.subTest(attempt):
                self.assertSucceeded(run(self.scenario, "-o", out + "/", "--frames", "1"))
                self.assertSequenceOk(out, 1)
                self.assertEqual(os.listdir(self.case_dir()), ["seq"])
                self.assertEqual(sorted(n for n in os.listdir(out) if n.startswith(".")), [])

    def test_failure_keeps_an_existing_sequence(self):
        # A run that fails must not destroy the previous good sequence.
        out = os.path.join(self.case_dir(), "seq")
        self.assertSucceeded(run(self.scenario, "-o", out, "--frames", "2"))
        before = snapshot(out)
        text = replace_once(self.scenario_text(), r"^noise_sigma: 0\.5$", "noise_sigma: -1.0")
        result = run(self.write("bad.yaml", text), "-o", out, "--frames", "2")
        self.assertOneLineError(result, "noise_sigma")
        self.assertEqual(snapshot(out), before)
        self.assertEqual(self.leftovers(out), [])

    # ---- check_sequence.py itself notices damage --------------------------------

    def damaged_copy(self, name):
        self.assertSucceeded(self.short_run)
        copy = os.path.join(self.case_dir(), name)
        shutil.copytree(self.short, copy)
        return copy

    def assertCheckFails(self, folder, fragment):
        report = check_sequence.check_sequence(folder, out=io.StringIO())
        self.assertTrue(any(fragment in failure for failure in report.failures),
                        f"no failure mentioning {fragment!r}: {report.failures}")

    def test_check_sequence_notices_damage(self):
        copy = self.damaged_copy("missing_frame")
        os.remove(os.path.join(copy, "frames", "000001.png"))
        self.assertCheckFails(copy, "000001.png")

        copy = self.damaged_copy("truncated_frame")
        path = os.path.join(copy, "frames", "000002.png")
        with open(path, "r+b") as stream:
            stream.truncate(os.path.getsize(path) // 2)
        self.assertCheckFails(copy, "truncated")

        copy = self.damaged_copy("wrong_size")
        camera = os.path.join(copy, "camera.yaml")
        with open(camera, encoding="utf-8") as stream:
            text = stream.read()
        with open(camera, "w", encoding="utf-8") as stream:
            stream.write(replace_once(text, r"^image_width: 640$", "image_width: 320"))
        self.assertCheckFails(copy, "camera.yaml says 320x480")

        copy = self.damaged_copy("wrong_uv")
        joints = os.path.join(copy, "ground_truth", "joints.csv")
        with open(joints, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
        fields = lines[2].split(",")
        fields[5] = str(float(fields[5]) + 0.01)
        lines[2] = ",".join(fields)
        with open(joints, "w", encoding="utf-8") as stream:
            stream.write("\n".join(lines) + "\n")
        self.assertCheckFails(copy, "u,v off the projection")

        copy = self.damaged_copy("nan")
        poses = os.path.join(copy, "ground_truth", "poses.csv")
        with open(poses, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
        lines[1] = ",".join(lines[1].split(",")[:2] + ["nan"] * 6)
        with open(poses, "w", encoding="utf-8") as stream:
            stream.write("\n".join(lines) + "\n")
        self.assertCheckFails(copy, "column 'tx'")

        copy = self.damaged_copy("expectation")
        report = check_sequence.check_sequence(copy, expect_frames=4,
                                               expect_max={"wrist": (100.0, 1.0)},
                                               out=io.StringIO())
        self.assertEqual(len([f for f in report.failures if "wrist" in f]), 2, report.failures)
        self.assertTrue(any("expected 4" in f for f in report.failures), report.failures)


def main():
    global SYNTH, DATA, WORK
    parser = argparse.ArgumentParser(description="Command-line tests of mimic-synth.",
                                     epilog="Further arguments go to unittest "
                                            "(e.g. -v, a test name).")
    parser.add_argument("--synth", required=True, metavar="PATH", help="the mimic-synth binary")
    parser.add_argument("--data", required=True, metavar="DIR", help="the project's data/ folder")
    parser.add_argument("--tmp", required=True, metavar="DIR", help="where to write test files")
    args, rest = parser.parse_known_args()
    SYNTH = os.path.abspath(args.synth)
    DATA = os.path.abspath(args.data)
    if not os.access(SYNTH, os.X_OK):
        parser.error(f"--synth {args.synth}: not an executable")
    if not os.path.isfile(os.path.join(DATA, "scenarios", "seed_arm.yaml")):
        parser.error(f"--data {args.data}: has no scenarios/seed_arm.yaml")
    WORK = cli_testing.make_work_dir(args.tmp)
    return cli_testing.run_unittests(WORK, rest)


if __name__ == "__main__":
    sys.exit(main())
