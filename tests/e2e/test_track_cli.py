"""Command-line tests of mimic-track: output, accuracy, overlays, errors, interruption.

A short seed_arm sequence (12 frames) is generated with mimic-synth once and
tracked by most tests; the interruption test generates a longer one (120
frames). Bad inputs are copies of the sequence's files with one thing
altered, written into the test's own folder (tmp_path).
"""

import os
import re
import shutil
import signal
import subprocess
import time

import cv2
import numpy as np
import pytest

from harness import (assert_complete_csvs, assert_one_line_error, assert_usage_error, case,
                     output, read_text, replace_once, run, write_text)
from mimic_analysis import csv_files, yaml_files
from mimic_analysis.png import png_size

PROGRAM = "mimic-track"
TIMEOUT_S = 120  # tracking 12 frames takes under a second, generating them about one
FRAMES = 12
LONG_FRAMES = 120  # about 3 s of tracking: long enough to interrupt after 1 s
MAX_JOINT_ERROR_M = 2e-3
OUTPUTS = ("joints.csv", "motion.csv", "poses.csv", "stats.csv")


def synthesise(synth, data, out, frames):
    """OUT: FRAMES frames of data/scenarios/seed_arm.yaml."""
    result = run(synth, os.path.join(data, "scenarios", "seed_arm.yaml"), "-o", out,
                 "--frames", frames, "--quiet")
    if result.returncode != 0:
        raise AssertionError(f"mimic-synth failed{output(result)}")
    return out


def read_outputs(out):
    """The four files, each validated against its schema by csv_files."""
    return {
        "joints": csv_files.read_joints(os.path.join(out, "joints.csv")),
        "motion": csv_files.read_csv(os.path.join(out, "motion.csv"), csv_files.MOTION),
        "poses": csv_files.read_csv(os.path.join(out, "poses.csv"), csv_files.POSES),
        "stats": csv_files.read_stats(os.path.join(out, "stats.csv")),
    }


def joint_errors(track, truth, frames):
    """joint -> (len(frames),) distances in metres between two JointTracks."""
    errors = {}
    for joint, positions in truth.positions.items():
        mine = dict(zip(track.frames.tolist(), track.positions[joint]))
        theirs = dict(zip(truth.frames.tolist(), positions))
        errors[joint] = np.array([np.linalg.norm(mine[k] - theirs[k]) for k in frames])
    return errors


@pytest.fixture(scope="module")
def short_run(mimic_track, mimic_synth, data_dir, tmp_path_factory):
    """The short sequence, tracked once with --quiet: (sequence folder, output
    folder, mimic-track's finished process)."""
    work = tmp_path_factory.mktemp("short")
    seq = synthesise(mimic_synth, data_dir, os.path.join(work, "seed_arm"), FRAMES)
    out = os.path.join(work, "seq_out")
    return seq, out, run(mimic_track, seq, "-o", out, "--quiet")


class TrackCliTest:
    @pytest.fixture(autouse=True)
    def given(self, mimic_track, mimic_synth, data_dir, short_run, tmp_path):
        """The commands, the short sequence tracked, and this test's own folder."""
        self.track, self.synth, self.data = mimic_track, mimic_synth, data_dir
        self.seq, self.out, self.quiet_run = short_run
        self.truth = csv_files.read_joints(os.path.join(self.seq, "ground_truth", "joints.csv"))
        self.tmp_path = str(tmp_path)

    def run(self, *args, cwd=None):
        return run(self.track, *args, cwd=cwd)

    def case_dir(self):
        return self.tmp_path

    def write(self, name, text):
        return write_text(os.path.join(self.tmp_path, name), text)

    def seq_text(self, name):
        return read_text(os.path.join(self.seq, name))

    def seq_file(self, name):
        return os.path.join(self.seq, name)

    def assert_succeeded(self, result):
        assert result.returncode == 0, output(result)
        assert result.stdout == ""

    def assert_tracked(self, out, frames=FRAMES, statuses=None):
        """All four files complete for `frames` frames, every status 'ok' unless
        `statuses` (frame -> status) says otherwise; returns the tables."""
        tables = read_outputs(out)
        expected = list(range(frames))
        assert tables["joints"].frames.tolist() == expected
        assert list(tables["joints"].positions) == list(self.truth.positions)
        for name in ("motion", "poses"):
            frames_of, rows = csv_files.per_key_rows(tables[name])
            assert frames_of.tolist() == expected, name
            assert list(rows) == ["upper_arm", "forearm"], name
        stats = tables["stats"]
        assert stats.frames.tolist() == expected
        want = [(statuses or {}).get(k, "ok") for k in expected]
        assert stats["status"] == want, stats["message"]
        return tables

    def assert_accurate(self, tables, frames):
        errors = joint_errors(tables["joints"], self.truth, frames)
        for joint, e in errors.items():
            assert e.max() < MAX_JOINT_ERROR_M, (f"{joint}: error {e.max() * 1e3:.2f} mm at frame "
                                                 f"{frames[int(e.argmax())]}")

    # ---- a good run ---------------------------------------------------------

    def test_help(self):
        result = self.run("--help")
        assert result.returncode == 0, output(result)
        assert "usage: mimic-track SOURCE -o DIR" in result.stdout

    def test_sequence_folder_is_tracked_within_2_mm(self):
        self.assert_succeeded(self.quiet_run)
        assert self.quiet_run.stderr == ""
        assert sorted(os.listdir(self.out)) == sorted(OUTPUTS)
        tables = self.assert_tracked(self.out)
        self.assert_accurate(tables, list(range(FRAMES)))
        # The image positions are the projections of the 3-D joints: within a
        # pixel of the truth's when the joints are within 2 mm at 1.5 m.
        for joint, columns in tables["joints"].columns.items():
            for axis in ("u", "v"):
                assert np.abs(columns[axis] - self.truth.columns[joint][axis]).max() < 1.5
        # Each joint's uncertainty: none in the ground truth; from the tracker
        # zero at the initialisation, then positive and below the 2 mm it is
        # accurate to (the seed's estimates are good to a fraction of that).
        assert not self.truth.has_sigma() and tables["joints"].has_sigma()
        for joint in tables["joints"].positions:
            sigma, sigma_px = tables["joints"].sigma(joint), tables["joints"].sigma_px(joint)
            assert np.all(sigma[0] == 0) and sigma_px[0] == 0, joint
            assert np.all(sigma[1:] > 0) and np.all(sigma[1:] < MAX_JOINT_ERROR_M), joint
            assert np.all(sigma_px[1:] > 0), joint
        motion = tables["motion"]
        first = motion.frames == 0
        for column in ("dtx", "dty", "dtz", "drx", "dry", "drz"):
            assert np.abs(motion[column][first]).max() < 1e-12, column
        assert np.all(tables["stats"]["points"] > 0)

    def test_progress_line_unless_quiet(self):
        out = os.path.join(self.case_dir(), "out")
        result = self.run(self.seq, "-o", out)
        self.assert_succeeded(result)
        assert f"frame {FRAMES} of {FRAMES}" in result.stderr
        assert f"mimic-track: {FRAMES} frames -> {out} (0 lost, 0 skipped)" in result.stderr
        self.assert_succeeded(self.quiet_run)
        assert self.quiet_run.stderr == ""

    def test_max_frames(self):
        out = os.path.join(self.case_dir(), "out")
        self.assert_succeeded(self.run(self.seq, "-o", out, "--max-frames", 5, "--quiet"))
        self.assert_tracked(out, frames=5)

    def test_overlay_folder(self):
        out = os.path.join(self.case_dir(), "out")
        overlay = os.path.join(out, "overlay") + "/"
        self.assert_succeeded(self.run(self.seq, "-o", out, "--overlay", overlay, "--quiet"))
        names = sorted(os.listdir(overlay))
        assert names == [f"{k:06d}.png" for k in range(FRAMES)]
        for name in names:
            assert png_size(os.path.join(overlay, name)) == (640, 480), name

    def test_overlay_video(self):
        out = os.path.join(self.case_dir(), "out")
        video = os.path.join(out, "overlay.avi")
        self.assert_succeeded(self.run(self.seq, "-o", out, "--overlay", video, "--quiet"))
        assert os.path.getsize(video) > 10000
        with open(video, "rb") as stream:
            head = stream.read(12)
        assert (head[:4], head[8:12]) == (b"RIFF", b"AVI ")

    def test_image_folder_with_overrides(self):
        folder = os.path.join(self.case_dir(), "frames")
        shutil.copytree(self.seq_file("frames"), folder)
        out = os.path.join(self.case_dir(), "out")
        files = ["--camera", self.seq_file("camera.yaml"), "--model", self.seq_file("model.yaml"),
                 "--init", self.seq_file("init.yaml")]
        self.assert_succeeded(self.run(folder, "-o", out, *files, "--quiet"))
        self.assert_accurate(self.assert_tracked(out), list(range(FRAMES)))
        # Each missing one is named, in the order they are looked for.
        for given, missing in ((files[2:], "--camera"), (files[:2] + files[4:], "--model"),
                               (files[:4], "--init")):
            with case(missing):
                result = self.run(folder, "-o", os.path.join(self.case_dir(), "none"), *given)
                assert_usage_error(result, PROGRAM, f"{missing} is needed", folder)
                assert not os.path.exists(os.path.join(self.case_dir(), "none"))

    # ---- bad input: exit 1, one line naming the file (and field) ------------

    def assert_bad_input(self, *args, fragments):
        out = os.path.join(self.case_dir(), "out")
        result = self.run(self.seq, "-o", out, "--quiet", *args)
        assert_one_line_error(result, PROGRAM, *fragments)

    def test_missing_camera_file(self):
        missing = os.path.join(self.case_dir(), "no_such_camera.yaml")
        self.assert_bad_input("--camera", missing, fragments=(missing, "no such file"))

    def test_camera_of_another_image_size(self):
        text = replace_once(self.seq_text("camera.yaml"), r"^image_width: 640$", "image_width: 800")
        text = replace_once(text, r"^image_height: 480$", "image_height: 600")
        camera = self.write("camera_800x600.yaml", text)
        self.assert_bad_input("--camera", camera,
                              fragments=("000000.png", "640x480", camera, "800x600"))

    def test_malformed_init(self):
        text = replace_once(self.seq_text("init.yaml"), r"^links:$", "links: [ {")
        init = self.write("malformed_init.yaml", text)
        result = self.run(self.seq, "-o", os.path.join(self.case_dir(), "out"), "--init", init)
        assert_one_line_error(result, PROGRAM, init, "YAML")
        # A parse error has no field; the line where parsing stopped stands in for it.
        assert re.search(r"\d", result.stderr.split(init, 1)[1]), "the message gives no line number"

    def test_init_with_a_nan(self):
        text = replace_once(self.seq_text("init.yaml"), r"(?<=name: elbow\n)(\s+u: )\S+",
                            r"\1.nan")
        init = self.write("nan_init.yaml", text)
        # The field is named by the elbow's place in the list, whatever it is.
        names = [joint["name"] for joint in yaml_files.load(self.seq_file("init.yaml"))["joints"]]
        field = f"joints[{names.index('elbow')}].u"
        self.assert_bad_input("--init", init, fragments=(init, field, "finite"))

    def test_init_without_a_joint(self):
        text = replace_once(self.seq_text("init.yaml"),
                            r"^   -\n      name: shoulder\n(?:      [uv]: .*\n){2}", "")
        init = self.write("no_shoulder_init.yaml", text)
        self.assert_bad_input("--init", init, fragments=(init, "'shoulder'"))

    # Without the wrist the forearm's direction is unknown: refused, not guessed.
    def test_init_without_the_wrist(self):
        text = replace_once(self.seq_text("init.yaml"),
                            r"^   -\n      name: wrist\n(?:      [uv]: .*\n){2}", "")
        init = self.write("no_wrist_init.yaml", text)
        self.assert_bad_input("--init", init, fragments=(init, "'wrist'"))

    def test_model_with_an_unknown_parent(self):
        text = replace_once(self.seq_text("model.yaml"), r"parent: upper_arm$",
                            "parent: collar_bone")
        model = self.write("unknown_parent.yaml", text)
        self.assert_bad_input("--model", model, fragments=(model, "links[1].parent", "collar_bone"))

    def test_missing_source(self):
        missing = os.path.join(self.case_dir(), "no_such_sequence")
        files = ["--camera", self.seq_file("camera.yaml"), "--model", self.seq_file("model.yaml"),
                 "--init", self.seq_file("init.yaml")]
        result = self.run(missing, "-o", os.path.join(self.case_dir(), "out"), *files)
        assert_one_line_error(result, PROGRAM, missing, "no such file")
        assert not os.path.exists(os.path.join(self.case_dir(), "out"))

    # A SOURCE that does not exist is bad input naming the path, not a usage error.
    def test_missing_source_without_overrides(self):
        missing = os.path.join(self.case_dir(), "no_such_sequence")
        result = self.run(missing, "-o", os.path.join(self.case_dir(), "out"))
        assert_one_line_error(result, PROGRAM, missing, "no such file")

    # ---- a frame that cannot be read ----------------------------------------

    def test_unreadable_frame_is_skipped(self):
        copy = os.path.join(self.case_dir(), "seed_arm")
        shutil.copytree(self.seq, copy)
        with open(os.path.join(copy, "frames", "000005.png"), "wb") as stream:
            stream.write(b"this is not a PNG file\n" * 40)
        out = os.path.join(self.case_dir(), "out")
        result = self.run(copy, "-o", out, "--quiet")
        self.assert_succeeded(result)
        # Said on stderr even with --quiet, and recorded in stats.csv.
        assert "mimic-track: skipped: " in result.stderr
        assert "000005.png" in result.stderr
        tables = self.assert_tracked(out, statuses={5: "skipped"})
        messages = dict(zip(tables["stats"].frames.tolist(), tables["stats"]["message"]))
        assert "000005.png" in messages[5]
        assert [messages[k] for k in range(FRAMES) if k != 5] == [""] * (FRAMES - 1)
        # The skipped frame keeps the last pose; tracking goes on from it.
        joints = tables["joints"]
        for joint, positions in joints.positions.items():
            np.testing.assert_array_equal(positions[5], positions[4], joint)
        self.assert_accurate(tables, [k for k in range(FRAMES) if k != 5])

    # ---- frames not all one size ---------------------------------------------

    def resized_copy(self, frame):
        """A copy of the sequence whose frame FRAME is half the size of the others."""
        copy = os.path.join(self.case_dir(), "seed_arm")
        shutil.copytree(self.seq, copy)
        path = os.path.join(copy, "frames", f"{frame:06d}.png")
        image = cv2.imread(path)
        assert cv2.imwrite(path, cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2)))
        return copy

    def test_first_frame_of_another_size_is_refused(self):
        copy = self.resized_copy(0)
        result = self.run(copy, "-o", os.path.join(self.case_dir(), "out"), "--quiet")
        assert_one_line_error(result, PROGRAM, "000000.png: 320x240 differs from "
                              f"{os.path.join(copy, 'camera.yaml')}: 640x480")
        assert not os.path.exists(os.path.join(self.case_dir(), "out", "joints.csv"))

    def test_later_frame_of_another_size_is_skipped_and_said(self):
        copy = self.resized_copy(5)
        out = os.path.join(self.case_dir(), "out")
        result = self.run(copy, "-o", out, "--quiet")
        self.assert_succeeded(result)
        # One line on stderr, also with --quiet, naming the frame and both sizes.
        wrong = f"000005.png: 320x240 differs from {os.path.join(copy, 'camera.yaml')}: 640x480"
        assert result.stderr == f"mimic-track: skipped: {wrong}\n", result.stderr
        tables = self.assert_tracked(out, statuses={5: "skipped"})
        messages = dict(zip(tables["stats"].frames.tolist(), tables["stats"]["message"]))
        assert messages[5] == wrong.replace(",", ";")
        self.assert_accurate(tables, [k for k in range(FRAMES) if k != 5])

    # ---- interruption --------------------------------------------------------

    def test_sigterm_leaves_complete_files(self):
        seq = synthesise(self.synth, self.data, os.path.join(self.case_dir(), "long"), LONG_FRAMES)
        out = os.path.join(self.case_dir(), "out")
        stats = os.path.join(out, "stats.csv")
        process = subprocess.Popen([self.track, seq, "-o", out, "--quiet"], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
        try:
            # About a second in, once some frames are written, and well before the end.
            start = time.monotonic()
            while process.poll() is None and time.monotonic() - start < 60:
                rows = read_text(stats).count("\n") - 1 if os.path.exists(stats) else 0
                if time.monotonic() - start >= 1.0 and rows >= 2:
                    break
                time.sleep(0.02)
            assert process.poll() is None, "mimic-track ended before it could be interrupted"
            process.send_signal(signal.SIGTERM)
            stdout, stderr = process.communicate(timeout=TIMEOUT_S)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        assert process.returncode == 130, f"\nstdout:\n{stdout}\nstderr:\n{stderr}"
        match = re.search(r"mimic-track: (\d+) frames before the interruption", stderr)
        assert match is not None, stderr
        done = int(match.group(1))
        assert done > 1
        assert done < LONG_FRAMES

        # No partial line anywhere: every file ends with a newline and every
        # row has the header's column count.
        frames = assert_complete_csvs(out, OUTPUTS)
        for name in OUTPUTS:
            assert frames[name] == list(range(done)), name

    # ---- usage errors: exit 2 -----------------------------------------------

    def test_usage_errors(self):
        out = os.path.join(self.case_dir(), "out")
        cases = {
            "unknown option": ([self.seq, "-o", out, "--bogus"], "unknown option --bogus"),
            "no output": ([self.seq], "-o DIR"),
            "no source": (["-o", out], "no SOURCE"),
            "two sources": ([self.seq, self.seq, "-o", out], "more than one SOURCE"),
            "bad levels": ([self.seq, "-o", out, "--levels", "0"], "--levels"),
            "bad exposure": ([self.seq, "-o", out, "--exposure", "1.5"], "--exposure"),
            "bad max frames": ([self.seq, "-o", out, "--max-frames", "x"], "--max-frames"),
            "max frames 3x": ([self.seq, "-o", out, "--max-frames", "3x"], "--max-frames"),
            "size with junk": (["/dev/video0", "-o", out, "--size", "640x480junk"], "--size"),
            "send without robot": ([self.seq, "-o", out, "--send", "udp://:9"], "--robot"),
            "missing value": ([self.seq, "-o", out, "--camera"], "--camera: 1 required FILE missing"),
            "bad size": (["/dev/video0", "-o", out, "--size", "640"], "--size: needs WIDTHxHEIGHT"),
            "bad fps": (["/dev/video0", "-o", out, "--fps", "0"], "--fps: needs"),
            "camera options on files": ([self.seq, "-o", out, "--fps", "25"],
                                        "are for cameras; " + self.seq + " is not one"),
            "camera without calibration": (["/dev/video0", "-o", out], "--camera is needed"),
        }
        for name, (args, fragment) in cases.items():
            with case(name):
                assert_usage_error(self.run(*args), PROGRAM, fragment)
                assert not os.path.exists(out)

