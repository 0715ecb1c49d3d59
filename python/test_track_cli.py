#!/usr/bin/python3
"""Command-line tests of mimic-track: output, accuracy, overlays, errors, interruption.

  test_track_cli.py --track build/bin/mimic-track --synth build/bin/mimic-synth --data data
                    --tmp build/python/tmp/track_cli [unittest options, e.g. -v or a test name]

A short seed_arm sequence (12 frames) is generated with mimic-synth once and
tracked by most tests; the interruption test generates a longer one (120
frames). Bad inputs are copies of the sequence's files with one thing
altered, written to a fresh folder under --tmp. That folder is removed when
every test passed and kept for inspection otherwise.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli_testing  # noqa: E402
from cli_testing import output, replace_once, read_text, png_size  # noqa: E402
import mimic_csv  # noqa: E402

TRACK = SYNTH = DATA = WORK = None  # set by main()
TIMEOUT_S = 120  # tracking 12 frames takes under a second, generating them about one
FRAMES = 12
LONG_FRAMES = 120  # about 3 s of tracking: long enough to interrupt after 1 s
MAX_JOINT_ERROR_M = 2e-3
ERROR_PREFIX = "mimic-track: error: "
OUTPUTS = ("joints.csv", "motion.csv", "poses.csv", "stats.csv")


def run(*args, cwd=None):
    return subprocess.run([TRACK, *map(str, args)], capture_output=True, text=True,
                          timeout=TIMEOUT_S, cwd=cwd)



def synthesise(out, frames):
    result = subprocess.run([SYNTH, os.path.join(DATA, "scenarios", "seed_arm.yaml"), "-o", out,
                             "--frames", str(frames), "--quiet"],
                            capture_output=True, text=True, timeout=TIMEOUT_S)
    if result.returncode != 0:
        raise AssertionError(f"mimic-synth failed{output(result)}")
    return out





def read_outputs(out):
    """The four files, each validated against its schema by mimic_csv."""
    return {
        "joints": mimic_csv.read_joints(os.path.join(out, "joints.csv")),
        "motion": mimic_csv.read_csv(os.path.join(out, "motion.csv"), mimic_csv.MOTION),
        "poses": mimic_csv.read_csv(os.path.join(out, "poses.csv"), mimic_csv.POSES),
        "stats": mimic_csv.read_stats(os.path.join(out, "stats.csv")),
    }


def joint_errors(track, truth, frames):
    """joint -> (len(frames),) distances in metres between two JointTracks."""
    errors = {}
    for joint, positions in truth.positions.items():
        mine = dict(zip(track.frames.tolist(), track.positions[joint]))
        theirs = dict(zip(truth.frames.tolist(), positions))
        errors[joint] = np.array([np.linalg.norm(mine[k] - theirs[k]) for k in frames])
    return errors


class TrackCliTest(cli_testing.CaseFiles, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.seq = synthesise(os.path.join(WORK, "seq", "seed_arm"), FRAMES)
        cls.truth = mimic_csv.read_joints(os.path.join(cls.seq, "ground_truth", "joints.csv"))
        cls.out = os.path.join(WORK, "seq_out")
        cls.quiet_run = run(cls.seq, "-o", cls.out, "--quiet")

    def seq_text(self, name):
        return read_text(os.path.join(self.seq, name))

    def seq_file(self, name):
        return os.path.join(self.seq, name)

    def assertSucceeded(self, result):
        self.assertEqual(result.returncode, 0, output(result))
        self.assertEqual(result.stdout, "")

    def assertTracked(self, out, frames=FRAMES, statuses=None):
        """All four files complete for `frames` frames, every status 'ok' unless
        `statuses` (frame -> status) says otherwise; returns the tables."""
        tables = read_outputs(out)
        expected = list(range(frames))
        self.assertEqual(tables["joints"].frames.tolist(), expected)
        self.assertEqual(list(tables["joints"].positions), list(self.truth.positions))
        for name in ("motion", "poses"):
            frames_of, rows = mimic_csv.per_key_rows(tables[name])
            self.assertEqual(frames_of.tolist(), expected, name)
            self.assertEqual(list(rows), ["upper_arm", "forearm"], name)
        stats = tables["stats"]
        self.assertEqual(stats.frames.tolist(), expected)
        want = [(statuses or {}).get(k, "ok") for k in expected]
        self.assertEqual(stats["status"], want, stats["message"])
        return tables

    def assertAccurate(self, tables, frames):
        errors = joint_errors(tables["joints"], self.truth, frames)
        for joint, e in errors.items():
            self.assertLess(e.max(), MAX_JOINT_ERROR_M,
                            f"{joint}: error {e.max() * 1e3:.2f} mm at frame "
                            f"{frames[int(e.argmax())]}")

    def assertOneLineError(self, result, *fragments, code=1):
        """Exit code 1 and a single stderr line naming the file and the field."""
        self.assertEqual(result.returncode, code, output(result))
        self.assertTrue(result.stderr.startswith(ERROR_PREFIX), result.stderr)
        self.assertEqual(result.stderr.count("\n"), 1, f"not one line:\n{result.stderr}")
        for fragment in fragments:
            self.assertIn(fragment, result.stderr)

    def assertUsageError(self, result, *fragments):
        self.assertEqual(result.returncode, 2, output(result))
        self.assertIn("usage: mimic-track", result.stderr)
        self.assertEqual(result.stdout, "")
        for fragment in fragments:
            self.assertIn(fragment, result.stderr)

    # ---- a good run ---------------------------------------------------------

    def test_help(self):
        result = run("--help")
        self.assertEqual(result.returncode, 0, output(result))
        self.assertIn("usage: mimic-track SOURCE -o DIR", result.stdout)

    def test_sequence_folder_is_tracked_within_2_mm(self):
        self.assertSucceeded(self.quiet_run)
        self.assertEqual(self.quiet_run.stderr, "")
        self.assertEqual(sorted(os.listdir(self.out)), sorted(OUTPUTS))
        tables = self.assertTracked(self.out)
        self.assertAccurate(tables, list(range(FRAMES)))
        # The image positions are the projections of the 3-D joints: within a
        # pixel of the truth's when the joints are within 2 mm at 1.5 m.
        for joint, columns in tables["joints"].columns.items():
            for axis in ("u", "v"):
                self.assertLess(np.abs(columns[axis] - self.truth.columns[joint][axis]).max(), 1.5)
        motion = tables["motion"]
        first = motion.frames == 0
        for column in ("dtx", "dty", "dtz", "drx", "dry", "drz"):
            self.assertLess(np.abs(motion[column][first]).max(), 1e-12, column)
        self.assertTrue(np.all(tables["stats"]["points"] > 0))

    def test_progress_line_unless_quiet(self):
        out = os.path.join(self.case_dir(), "out")
        result = run(self.seq, "-o", out)
        self.assertSucceeded(result)
        self.assertIn(f"frame {FRAMES} of {FRAMES}", result.stderr)
        self.assertIn(f"mimic-track: {FRAMES} frames -> {out} (0 lost, 0 skipped)", result.stderr)
        self.assertSucceeded(self.quiet_run)
        self.assertEqual(self.quiet_run.stderr, "")

    def test_max_frames(self):
        out = os.path.join(self.case_dir(), "out")
        self.assertSucceeded(run(self.seq, "-o", out, "--max-frames", 5, "--quiet"))
        self.assertTracked(out, frames=5)

    def test_overlay_folder(self):
        out = os.path.join(self.case_dir(), "out")
        overlay = os.path.join(out, "overlay") + "/"
        self.assertSucceeded(run(self.seq, "-o", out, "--overlay", overlay, "--quiet"))
        names = sorted(os.listdir(overlay))
        self.assertEqual(names, [f"{k:06d}.png" for k in range(FRAMES)])
        for name in names:
            self.assertEqual(png_size(os.path.join(overlay, name)), (640, 480), name)

    def test_overlay_video(self):
        out = os.path.join(self.case_dir(), "out")
        video = os.path.join(out, "overlay.avi")
        self.assertSucceeded(run(self.seq, "-o", out, "--overlay", video, "--quiet"))
        self.assertGreater(os.path.getsize(video), 10000)
        with open(video, "rb") as stream:
            head = stream.read(12)
        self.assertEqual((head[:4], head[8:12]), (b"RIFF", b"AVI "))

    def test_image_folder_with_overrides(self):
        folder = os.path.join(self.case_dir(), "frames")
        shutil.copytree(self.seq_file("frames"), folder)
        out = os.path.join(self.case_dir(), "out")
        files = ["--camera", self.seq_file("camera.yaml"), "--model", self.seq_file("model.yaml"),
                 "--init", self.seq_file("init.yaml")]
        self.assertSucceeded(run(folder, "-o", out, *files, "--quiet"))
        self.assertAccurate(self.assertTracked(out), list(range(FRAMES)))
        # Each missing one is named, in the order they are looked for.
        for given, missing in ((files[2:], "--camera"), (files[:2] + files[4:], "--model"),
                               (files[:4], "--init")):
            with self.subTest(missing):
                result = run(folder, "-o", os.path.join(self.case_dir(), "none"), *given)
                self.assertUsageError(result, f"{missing} is needed", folder)
                self.assertFalse(os.path.exists(os.path.join(self.case_dir(), "none")))

    # ---- bad input: exit 1, one line naming the file (and field) ------------

    def assertBadInput(self, *args, fragments):
        out = os.path.join(self.case_dir(), "out")
        result = run(self.seq, "-o", out, "--quiet", *args)
        self.assertOneLineError(result, *fragments)

    def test_missing_camera_file(self):
        missing = os.path.join(self.case_dir(), "no_such_camera.yaml")
        self.assertBadInput("--camera", missing, fragments=(missing, "no such file"))

    def test_camera_of_another_image_size(self):
        text = replace_once(self.seq_text("camera.yaml"), r"^image_width: 640$", "image_width: 800")
        text = replace_once(text, r"^image_height: 480$", "image_height: 600")
        camera = self.write("camera_800x600.yaml", text)
        self.assertBadInput("--camera", camera,
                            fragments=("000000.png", "640x480", camera, "800x600"))

    def test_malformed_init(self):
        text = replace_once(self.seq_text("init.yaml"), r"^links:$", "links: [ {")
        init = self.write("malformed_init.yaml", text)
        result = run(self.seq, "-o", os.path.join(self.case_dir(), "out"), "--init", init)
        self.assertOneLineError(result, init, "YAML")
        # A parse error has no field; the line where parsing stopped stands in for it.
        self.assertRegex(result.stderr.split(init, 1)[1], r"\d", "the message gives no line number")

    def test_init_with_a_nan(self):
        text = replace_once(self.seq_text("init.yaml"), r"(?<=name: elbow\n)(\s+u: )\S+",
                            r"\1.nan")
        init = self.write("nan_init.yaml", text)
        # The field is named by the elbow's place in the list, whatever it is.
        names = re.findall(r"name: (\w+)", text.split("links:")[0])
        field = f"joints[{names.index('elbow')}].u"
        self.assertBadInput("--init", init, fragments=(init, field, "finite"))

    def test_init_without_a_joint(self):
        text = replace_once(self.seq_text("init.yaml"),
                            r"^   -\n      name: shoulder\n(?:      [uv]: .*\n){2}", "")
        init = self.write("no_shoulder_init.yaml", text)
        self.assertBadInput("--init", init, fragments=(init, "'shoulder'"))

    # Without the wrist the forearm's direction is unknown: refused, not guessed.
    def test_init_without_the_wrist(self):
        text = replace_once(self.seq_text("init.yaml"),
                            r"^   -\n      name: wrist\n(?:      [uv]: .*\n){2}", "")
        init = self.write("no_wrist_init.yaml", text)
        self.assertBadInput("--init", init, fragments=(init, "'wrist'"))

    def test_model_with_an_unknown_parent(self):
        text = replace_once(self.seq_text("model.yaml"), r"parent: upper_arm$",
                            "parent: collar_bone")
        model = self.write("unknown_parent.yaml", text)
        self.assertBadInput("--model", model, fragments=(model, "links[1].parent", "collar_bone"))

    def test_missing_source(self):
        missing = os.path.join(self.case_dir(), "no_such_sequence")
        files = ["--camera", self.seq_file("camera.yaml"), "--model", self.seq_file("model.yaml"),
                 "--init", self.seq_file("init.yaml")]
        result = run(missing, "-o", os.path.join(self.case_dir(), "out"), *files)
        self.assertOneLineError(result, missing, "no such file")
        self.assertFalse(os.path.exists(os.path.join(self.case_dir(), "out")))

    # A SOURCE that does not exist is bad input naming the path, not a usage error.
    def test_missing_source_without_overrides(self):
        missing = os.path.join(self.case_dir(), "no_such_sequence")
        result = run(missing, "-o", os.path.join(self.case_dir(), "out"))
        self.assertOneLineError(result, missing, "no such file")

    # ---- a frame that cannot be read ----------------------------------------

    def test_unreadable_frame_is_skipped(self):
        copy = os.path.join(self.case_dir(), "seed_arm")
        shutil.copytree(self.seq, copy)
        with open(os.path.join(copy, "frames", "000005.png"), "wb") as stream:
            stream.write(b"this is not a PNG file\n" * 40)
        out = os.path.join(self.case_dir(), "out")
        result = run(copy, "-o", out, "--quiet")
        self.assertSucceeded(result)
        # Said on stderr even with --quiet, and recorded in stats.csv.
        self.assertIn("mimic-track: skipped: ", result.stderr)
        self.assertIn("000005.png", result.stderr)
        tables = self.assertTracked(out, statuses={5: "skipped"})
        messages = dict(zip(tables["stats"].frames.tolist(), tables["stats"]["message"]))
        self.assertIn("000005.png", messages[5])
        self.assertEqual([messages[k] for k in range(FRAMES) if k != 5], [""] * (FRAMES - 1))
        # The skipped frame keeps the last pose; tracking goes on from it.
        joints = tables["joints"]
        for joint, positions in joints.positions.items():
            np.testing.assert_array_equal(positions[5], positions[4], joint)
        self.assertAccurate(tables, [k for k in range(FRAMES) if k != 5])

    # ---- interruption --------------------------------------------------------

    def test_sigterm_leaves_complete_files(self):
        seq = synthesise(os.path.join(self.case_dir(), "long"), LONG_FRAMES)
        out = os.path.join(self.case_dir(), "out")
        stats = os.path.join(out, "stats.csv")
        process = subprocess.Popen([TRACK, seq, "-o", out, "--quiet"], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
        try:
            # About a second in, once some frames are written, and well before the end.
            start = time.monotonic()
            while process.poll() is None and time.monotonic() - start < 60:
                rows = read_text(stats).count("\n") - 1 if os.path.exists(stats) else 0
                if time.monotonic() - start >= 1.0 and rows >= 2:
                    break
                time.sleep(0.02)
            self.assertIsNone(process.poll(), "mimic-track ended before it could be interrupted")
            process.send_signal(signal.SIGTERM)
            stdout, stderr = process.communicate(timeout=TIMEOUT_S)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        self.assertEqual(process.returncode, 130, f"\nstdout:\n{stdout}\nstderr:\n{stderr}")
        match = re.search(r"mimic-track: (\d+) frames before the interruption", stderr)
        self.assertIsNotNone(match, stderr)
        done = int(match.group(1))
        self.assertGreater(done, 1)
        self.assertLess(done, LONG_FRAMES)

        # No partial line anywhere: every file ends with a newline and every
        # row has the header's column count.
        frames = cli_testing.assert_complete_csvs(self, out, OUTPUTS)
        for name in OUTPUTS:
            self.assertEqual(frames[name], list(range(done)), name)

    # ---- usage errors: exit 2 -----------------------------------------------

    def test_usage_errors(self):
        out = os.path.join(self.case_dir(), "out")
        cases = {
            "unknown option": ([self.seq, "-o", out, "--bogus"], "unknown option --bogus"),
            "no output": ([self.seq], "-o DIR"),
            "no source": (["-o", out], "no SOURCE"),
            "two sources": ([self.seq, self.seq, "-o", out], "more than one SOURCE"),
            "bad levels": ([self.seq, "-o", out, "--levels", "0"], "--levels"),
            "bad max frames": ([self.seq, "-o", out, "--max-frames", "x"], "--max-frames"),
            "missing value": ([self.seq, "-o", out, "--camera"], "--camera needs a file"),
            "bad size": (["/dev/video0", "-o", out, "--size", "640"], "--size needs WIDTHxHEIGHT"),
            "bad fps": (["/dev/video0", "-o", out, "--fps", "0"], "--fps needs"),
            "camera options on files": ([self.seq, "-o", out, "--fps", "25"],
                                        "are for cameras; " + self.seq + " is not one"),
            "camera without calibration": (["/dev/video0", "-o", out], "--camera is needed"),
        }
        for name, (args, fragment) in cases.items():
            with self.subTest(name):
                self.assertUsageError(run(*args), fragment)
                self.assertFalse(os.path.exists(out))


def main():
    global TRACK, SYNTH, DATA, WORK
    parser = argparse.ArgumentParser(description="Command-line tests of mimic-track.",
                                     epilog="Further arguments go to unittest "
                                            "(e.g. -v, a test name).")
    parser.add_argument("--track", required=True, metavar="PATH", help="the mimic-track binary")
    parser.add_argument("--synth", required=True, metavar="PATH", help="the mimic-synth binary")
    parser.add_argument("--data", required=True, metavar="DIR", help="the project's data/ folder")
    parser.add_argument("--tmp", required=True, metavar="DIR", help="where to write test files")
    args, rest = parser.parse_known_args()
    TRACK = os.path.abspath(args.track)
    SYNTH = os.path.abspath(args.synth)
    DATA = os.path.abspath(args.data)
    for option, path in (("--track", TRACK), ("--synth", SYNTH)):
        if not os.access(path, os.X_OK):
            parser.error(f"{option} {path}: not an executable")
    if not os.path.isfile(os.path.join(DATA, "scenarios", "seed_arm.yaml")):
        parser.error(f"--data {args.data}: has no scenarios/seed_arm.yaml")
    WORK = cli_testing.make_work_dir(args.tmp)
    return cli_testing.run_unittests(WORK, rest)


if __name__ == "__main__":
    sys.exit(main())
