"""Validates a sequence folder as mimic-synth writes it (README.md "Files",
"Sequence folder").

Checks that the files are all there, that frames/ holds exactly the frames
sequence.yaml announces at camera.yaml's size, that the ground truth has one
finite row per frame per joint (or link) and agrees with itself (u,v with the
projection of x,y,z; joints with link poses; motion with pose differences;
init.yaml with frame 0), and prints each joint's largest frame-to-frame
displacement, optionally against expected values. Exit status 0 when
everything holds, 1 when something failed (each failure on its own line),
2 on a usage error.

  check_sequence.py build/sequences/seed_arm --expect-frames 400 \\
      --expect-max shoulder=0.5,2.22 elbow=1.15,4.95 wrist=1.89,9.15
"""

import argparse
import os
import re
import sys
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import csv_files, png, yaml_files

REQUIRED_FILES = ("camera.yaml", "model.yaml", "init.yaml", "sequence.yaml",
                  "ground_truth/joints.csv", "ground_truth/poses.csv", "ground_truth/motion.csv")
FRAME_PATTERN = "frames/%06d.png"
PROJECTION_TOLERANCE_PX = 1e-3
# CSV values carry 9 significant digits; these bound the disagreement that
# rounding alone can cause, with a wide margin.
POSITION_TOLERANCE_M = 1e-7
ROTATION_TOLERANCE = 1e-6
# sequence.yaml's color -> the PNG colour type cv::imwrite gives its frames.
PNG_COLOR_TYPE = {1: png.COLOR_TYPE_RGB, 0: png.COLOR_TYPE_GREY}


class CheckFailed(Exception):
    """A failure that stops the checks depending on it."""


class Report:
    def __init__(self) -> None:
        self.failures: List[str] = []
        self.notes: List[str] = []

    def fail(self, message: str) -> None:
        self.failures.append(message)

    def note(self, message: str) -> None:
        self.notes.append(message)


# ---- fields of the YAML files, as yaml_files.load gives them -----------------

def yaml_scalar(data: Dict[str, Any], key: str, path: str) -> Any:
    value = data.get(key)
    if value is None or value == "" or isinstance(value, (dict, list, np.ndarray)):
        raise CheckFailed(f"{path}: {key}: missing")
    return value


def yaml_int(data: Dict[str, Any], key: str, path: str) -> int:
    value = yaml_scalar(data, key, path)
    if not isinstance(value, int):
        raise CheckFailed(f"{path}: {key}: '{value}' is not an integer")
    return value


def yaml_matrix(data: Dict[str, Any], key: str, path: str,
                required: bool = True) -> Optional[np.ndarray]:
    """The rows x cols matrix of `key: !!opencv-matrix`; None if absent and not required."""
    if key not in data and not required:
        return None
    matrix = data.get(key)
    if not isinstance(matrix, np.ndarray):
        raise CheckFailed(f"{path}: {key}: missing or not an !!opencv-matrix")
    if not np.all(np.isfinite(matrix)):
        raise CheckFailed(f"{path}: {key}: not all finite")
    return matrix


def yaml_list_of_maps(data: Dict[str, Any], key: str, path: str) -> List[Dict[str, Any]]:
    """The items of the top-level list `key`; an item that is not a map counts as empty."""
    if key not in data:
        raise CheckFailed(f"{path}: {key}: missing")
    items = data[key]
    if items is None:
        return []
    if not isinstance(items, list):
        raise CheckFailed(f"{path}: {key}: not a list")
    return [item if isinstance(item, dict) else {} for item in items]


def number(value: Any) -> float:
    """A YAML field as a float; nan when it is not a number."""
    return float(value) if isinstance(value, (int, float)) else float("nan")


# ---- geometry ---------------------------------------------------------------

def rotation_matrices(vectors: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for an (N, 3) array of rotation vectors -> (N, 3, 3)."""
    theta = np.linalg.norm(vectors, axis=1)
    small = theta < 1e-12
    axis = np.where(small[:, None], 0.0, vectors / np.where(small, 1.0, theta)[:, None])
    k = np.zeros((len(vectors), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3)[None] + s * k + (1 - c) * (k @ k)


def project(camera_matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pinhole projection without distortion of (N, 3) camera-frame points -> (N, 2) px."""
    normalised = points[:, :2] / points[:, 2:3]
    return normalised * np.diag(camera_matrix)[:2] + camera_matrix[:2, 2]


def displacement_maxima(track: csv_files.JointTrack,
                        image_points: Dict[str, np.ndarray]) -> Dict[str, Tuple[float, float]]:
    """Per joint: the largest frame-to-frame 3-D step (cm) and image step (px)."""
    maxima = {}
    for joint, xyz in track.positions.items():
        if len(xyz) < 2:
            maxima[joint] = (0.0, 0.0)
            continue
        step_3d = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
        step_px = np.linalg.norm(np.diff(image_points[joint], axis=0), axis=1)
        maxima[joint] = (float(step_3d.max() * 100), float(step_px.max()))
    return maxima


# ---- the checks -------------------------------------------------------------

def check_frames(directory: str, frames: int, width: int, height: int, color: Optional[int],
                 report: Report) -> None:
    frame_dir = os.path.join(directory, "frames")
    if not os.path.isdir(frame_dir):
        report.fail(f"{frame_dir}: missing")
        return
    present = set(os.listdir(frame_dir))
    expected = [FRAME_PATTERN.split("/")[1] % k for k in range(frames)]
    missing = [name for name in expected if name not in present]
    unexpected = sorted(present - set(expected))
    if missing:
        report.fail(f"{frame_dir}: {len(missing)} of {frames} frames missing, first {missing[0]}")
    if unexpected:
        report.fail(f"{frame_dir}: {len(unexpected)} unexpected entries, first {unexpected[0]} "
                    f"(expected exactly 000000.png .. {expected[-1]})")
    wrong = []
    for name in expected:
        if name not in present:
            continue
        path = os.path.join(frame_dir, name)
        try:
            w, h, depth, color_type = png.png_info(path)
        except (png.PngError, OSError) as error:
            wrong.append(str(error))
            continue
        if (w, h) != (width, height):
            wrong.append(f"{path}: {w}x{h}, camera.yaml says {width}x{height}")
        elif depth != 8:
            wrong.append(f"{path}: bit depth {depth}, expected 8")
        elif color is not None and color in PNG_COLOR_TYPE and color_type != PNG_COLOR_TYPE[color]:
            wrong.append(f"{path}: PNG colour type {color_type}, sequence.yaml color: {color} "
                         f"means {PNG_COLOR_TYPE[color]}")
    if wrong:
        report.fail(f"{wrong[0]} ({len(wrong)} frames wrong)")


def check_ground_truth(directory: str, frames: Optional[int], camera_matrix: Optional[np.ndarray],
                       distortion: bool, links: List[Dict[str, Any]], report: Report):
    """Returns (track, image points per joint), or None when joints.csv is unusable."""
    gt = os.path.join(directory, "ground_truth")
    joints_path = os.path.join(gt, "joints.csv")
    try:
        track = csv_files.read_joints(joints_path)
    except (csv_files.CsvError, OSError) as error:
        report.fail(str(error))
        return None
    if frames is not None and not np.array_equal(track.frames, np.arange(frames)):
        report.fail(f"{joints_path}: frames {int(track.frames[0])}..{int(track.frames[-1])} "
                    f"({len(track.frames)} distinct), sequence.yaml says 0..{frames - 1}")

    link_names = [link.get("name", "") for link in links]
    model_joints = [link.get("joint", "") for link in links]
    model_joints += [link["end"] for link in links if link.get("end") and link["end"]
                     not in model_joints]
    if links and sorted(track.positions) != sorted(model_joints):
        report.fail(f"{joints_path}: joints {', '.join(track.positions)}; model.yaml has "
                    f"{', '.join(model_joints)}")

    # u,v are the camera's projection of x,y,z.
    image_points: Dict[str, np.ndarray] = {}
    has_uv = all({"u", "v"} <= set(columns) for columns in track.columns.values())
    if has_uv:
        image_points = {j: np.column_stack([c["u"], c["v"]]) for j, c in track.columns.items()}
    else:
        report.fail(f"{joints_path}: header: columns u,v missing (the ground truth has them)")
    if camera_matrix is not None and distortion:
        report.note("camera.yaml has non-zero distortion: u,v projection check skipped")
    elif camera_matrix is not None:
        for joint, xyz in track.positions.items():
            if np.any(xyz[:, 2] <= 0):
                report.fail(f"{joints_path}: joint '{joint}' is behind the camera (z <= 0)")
                continue
            projected = project(camera_matrix, xyz)
            if not has_uv:
                image_points[joint] = projected
                continue
            error = np.abs(projected - image_points[joint]).max(axis=1)
            worst = int(np.argmax(error))
            if error[worst] > PROJECTION_TOLERANCE_PX:
                report.fail(f"{joints_path}: joint '{joint}' frame {int(track.frames[worst])}: "
                            f"u,v off the projection of x,y,z by {error[worst]:.3g} px "
                            f"(tolerance {PROJECTION_TOLERANCE_PX} px)")
    if not image_points:
        return None

    # The other two files: same frames, one row per link, consistent with joints.
    poses = {}
    for name, schema in (("poses.csv", csv_files.POSES), ("motion.csv", csv_files.MOTION)):
        path = os.path.join(gt, name)
        try:
            table = csv_files.read_csv(path, schema)
            table_frames, rows = csv_files.per_key_rows(table)
        except (csv_files.CsvError, OSError) as error:
            report.fail(str(error))
            continue
        if not np.array_equal(table_frames, track.frames):
            report.fail(f"{path}: frames differ from joints.csv's")
            continue
        if links and list(rows) != link_names:
            report.fail(f"{path}: links {', '.join(rows)}; model.yaml has {', '.join(link_names)}")
            continue
        columns = schema.columns[2:]
        poses[name] = {key: np.column_stack([table.numeric[c][index] for c in columns])
                       for key, index in rows.items()}
    if "poses.csv" in poses:
        for link in links:
            joint, name = link.get("joint"), link.get("name")
            if joint in track.positions and name in poses["poses.csv"]:
                error = np.abs(poses["poses.csv"][name][:, :3] - track.positions[joint]).max()
                if error > POSITION_TOLERANCE_M:
                    report.fail(f"{joints_path}: joint '{joint}' is off link '{name}''s origin in "
                                f"poses.csv by {error:.3g} m")
    if "poses.csv" in poses and "motion.csv" in poses:
        motion_path = os.path.join(gt, "motion.csv")
        for name, pose in poses["poses.csv"].items():
            motion = poses["motion.csv"][name]
            if np.abs(motion[0]).max() != 0:
                report.fail(f"{motion_path}: link '{name}' frame 0: motion is not zero")
            if len(pose) < 2:
                continue
            dt_error = np.abs(np.diff(pose[:, :3], axis=0) - motion[1:, :3]).max()
            rotations = rotation_matrices(pose[:, 3:])
            steps = rotations[1:] @ np.transpose(rotations[:-1], (0, 2, 1))
            dr_error = np.abs(rotation_matrices(motion[1:, 3:]) - steps).max()
            if dt_error > POSITION_TOLERANCE_M * 2:
                report.fail(f"{motion_path}: link '{name}': dtx,dty,dtz differ from the poses.csv "
                            f"translation steps by {dt_error:.3g} m")
            if dr_error > ROTATION_TOLERANCE:
                report.fail(f"{motion_path}: link '{name}': drx,dry,drz differ from the poses.csv "
                            f"rotation steps by {dr_error:.3g}")
    return track, image_points


def check_init(directory: str, track: csv_files.JointTrack, image_points: Dict[str, np.ndarray],
               links: List[Dict[str, Any]], report: Report) -> None:
    """init.yaml (the tracker's input) must be frame 0 of the ground truth."""
    path = os.path.join(directory, "init.yaml")
    try:
        data = yaml_files.load(path)
        joints = yaml_list_of_maps(data, "joints", path)
        init_links = yaml_list_of_maps(data, "links", path)
    except (CheckFailed, yaml_files.YamlError, OSError) as error:
        report.fail(str(error))
        return
    names = [j.get("name") for j in joints]
    if sorted(names) != sorted(track.positions):
        report.fail(f"{path}: joints: {', '.join(map(str, names))}; joints.csv has "
                    f"{', '.join(track.positions)}")
        return
    for i, joint in enumerate(joints):
        uv = np.array([number(joint.get("u")), number(joint.get("v"))])
        if not np.all(np.isfinite(uv)):
            report.fail(f"{path}: joints[{i}]: u and v must be numbers")
            continue
        error = np.abs(uv - image_points[joint["name"]][0]).max()
        if error > PROJECTION_TOLERANCE_PX:
            report.fail(f"{path}: joints[{i}] ({joint['name']}): u,v off frame 0 of joints.csv "
                        f"by {error:.3g} px")
    model_lengths = {link.get("name"): link.get("length") for link in links}
    for i, link in enumerate(init_links):
        length = number(link.get("length"))
        if not length > 0:
            report.fail(f"{path}: links[{i}].length: must be a positive number")
        elif link.get("name") not in model_lengths:
            report.fail(f"{path}: links[{i}].name: '{link.get('name')}' is not a model.yaml link")
        elif not abs(number(model_lengths[link["name"]]) - length) <= 1e-9:
            report.fail(f"{path}: links[{i}].length: {length}, model.yaml says "
                        f"{model_lengths[link['name']]}")


def check_sequence(directory: str, expect_frames: Optional[int] = None,
                   expect_max: Optional[Dict[str, Tuple[float, float]]] = None,
                   tolerance: float = 0.10, out=None) -> Report:
    """Runs every check on `directory`, prints the displacement table to `out`
    (default stdout)."""
    out = sys.stdout if out is None else out
    report = Report()
    if not os.path.isdir(directory):
        report.fail(f"{directory}: not a folder")
        return report
    for name in REQUIRED_FILES:
        if not os.path.isfile(os.path.join(directory, name)):
            report.fail(f"{os.path.join(directory, name)}: missing")
    # The writer goes through FILE.tmp and DIR.partial-PID; neither may survive.
    for root, dirs, files in os.walk(directory):
        for name in dirs + files:
            if name.endswith(".tmp") or ".partial-" in name or ".old-" in name:
                report.fail(f"{os.path.join(root, name)}: leftover temporary file")

    frames = color = None
    path = os.path.join(directory, "sequence.yaml")
    try:
        data = yaml_files.load(path)
        frames = yaml_int(data, "frames", path)
        if frames < 1:
            report.fail(f"{path}: frames: {frames}, must be positive")
            frames = None
        color = yaml_int(data, "color", path)
        pattern = yaml_scalar(data, "frame_pattern", path)
        if pattern != FRAME_PATTERN:
            report.fail(f"{path}: frame_pattern: '{pattern}', expected '{FRAME_PATTERN}'")
        for key in ("name", "fps", "noise_sigma", "seed"):
            yaml_scalar(data, key, path)
        if "exposure" in data:  # the tracker's motion blur; older sequences have none
            exposure = float(yaml_scalar(data, "exposure", path))
            if not 0 <= exposure <= 1:
                report.fail(f"{path}: exposure: {exposure}, must be in [0, 1]")
    except (CheckFailed, yaml_files.YamlError, OSError) as error:
        report.fail(str(error))
    if expect_frames is not None and frames is not None and frames != expect_frames:
        report.fail(f"{path}: frames: {frames}, expected {expect_frames}")

    camera_matrix = None
    distortion = False
    width = height = None
    path = os.path.join(directory, "camera.yaml")
    try:
        data = yaml_files.load(path)
        width = yaml_int(data, "image_width", path)
        height = yaml_int(data, "image_height", path)
        camera_matrix = yaml_matrix(data, "camera_matrix", path)
        if camera_matrix.shape != (3, 3):
            raise CheckFailed(f"{path}: camera_matrix: {camera_matrix.shape[0]}x"
                              f"{camera_matrix.shape[1]}, expected 3x3")
        coefficients = yaml_matrix(data, "distortion_coefficients", path, required=False)
        distortion = coefficients is not None and bool(np.any(coefficients != 0))
    except (CheckFailed, yaml_files.YamlError, OSError) as error:
        report.fail(str(error))
        camera_matrix = None

    links: List[Dict[str, Any]] = []
    path = os.path.join(directory, "model.yaml")
    try:
        links = yaml_list_of_maps(yaml_files.load(path), "links", path)
        for i, link in enumerate(links):
            for field in ("name", "joint", "length"):
                if field not in link:
                    raise CheckFailed(f"{path}: links[{i}].{field}: missing")
        if not links:
            raise CheckFailed(f"{path}: links: empty")
    except (CheckFailed, yaml_files.YamlError, OSError) as error:
        report.fail(str(error))
        links = []

    if frames is not None and width is not None and height is not None:
        check_frames(directory, frames, width, height, color, report)

    result = check_ground_truth(directory, frames, camera_matrix, distortion, links, report)
    if result is None:
        return report
    track, image_points = result
    check_init(directory, track, image_points, links, report)

    maxima = displacement_maxima(track, image_points)
    print("largest frame-to-frame displacement:", file=out)
    print(f"  {'joint':<12} {'3-D (cm)':>10} {'image (px)':>10}"
          + (f"   {'expected (cm, px)':>20}" if expect_max else ""), file=out)
    for joint, (cm, px) in maxima.items():
        line = f"  {joint:<12} {cm:10.3f} {px:10.3f}"
        if expect_max and joint in expect_max:
            want_cm, want_px = expect_max[joint]
            bad = [f"{what} {got:.3f} {unit}, expected {want:g} +- {tolerance:.0%}"
                   for what, got, want, unit in (("3-D", cm, want_cm, "cm"),
                                                 ("image", px, want_px, "px"))
                   if abs(got - want) > tolerance * abs(want)]
            line += f"   {want_cm:>9g}, {want_px:<9g} {'FAIL' if bad else 'ok'}"
            for message in bad:
                report.fail(f"joint '{joint}': largest frame-to-frame displacement {message}")
        print(line, file=out)
    for joint in sorted(set(expect_max or {}) - set(maxima)):
        report.fail(f"--expect-max {joint}: no such joint in joints.csv "
                    f"(joints: {', '.join(maxima)})")
    return report


def parse_expectation(text: str) -> Tuple[str, Tuple[float, float]]:
    match = re.fullmatch(r"([^=\s]+)=([^,]+),([^,]+)", text)
    try:
        if not match:
            raise ValueError
        cm, px = float(match.group(2)), float(match.group(3))
        if not (cm > 0 and px > 0):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"'{text}' is not JOINT=CM,PX with positive numbers") from None
    return match.group(1), (cm, px)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Validate a sequence folder written by mimic-synth and print each joint's "
                    "largest frame-to-frame displacement.",
        epilog="Exit status: 0 all checks passed, 1 a check failed, 2 usage error.")
    parser.add_argument("directory", metavar="DIR", help="the sequence folder")
    parser.add_argument("--expect-frames", type=int, metavar="N",
                        help="fail unless sequence.yaml announces N frames")
    parser.add_argument("--expect-max", type=parse_expectation, nargs="+", action="extend",
                        metavar="JOINT=CM,PX", default=[],
                        help="expected largest frame-to-frame displacement of a joint: 3-D in cm "
                             "and image in px (repeatable)")
    parser.add_argument("--tolerance", type=float, default=0.10, metavar="REL",
                        help="relative tolerance of --expect-max (default 0.10)")
    args = parser.parse_args(argv)
    if not args.tolerance >= 0:
        parser.error("--tolerance must be >= 0")
    if args.expect_frames is not None and args.expect_frames < 1:
        parser.error("--expect-frames must be positive")

    report = check_sequence(args.directory, args.expect_frames, dict(args.expect_max),
                            args.tolerance)
    for note in report.notes:
        print(f"check_sequence: note: {note}")
    for failure in report.failures:
        print(f"check_sequence: FAIL: {failure}", file=sys.stderr)
    if report.failures:
        print(f"check_sequence: {args.directory}: {len(report.failures)} checks failed",
              file=sys.stderr)
        return 1
    print(f"check_sequence: {args.directory}: ok")
    return 0
