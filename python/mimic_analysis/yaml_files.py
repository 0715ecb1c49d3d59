"""mimic's YAML files (camera.yaml, model.yaml, init.yaml, sequence.yaml, ...)
read with cv2.FileStorage, the parser the C++ side reads them with (README.md
"Files": every YAML file is OpenCV cv::FileStorage YAML), so Python never
accepts or refuses a file that mimic itself would read otherwise."""

from typing import Any, Dict

import cv2

HEADER = "%YAML:1.0"
# The fields of an !!opencv-matrix map, which FileNode.mat() reads.
MATRIX_FIELDS = {"rows", "cols", "dt", "data"}


class YamlError(ValueError):
    """A file cv2.FileStorage cannot read. str(error) is one line: FILE: [FIELD: ]what."""


def _opencv_reason(error: Exception) -> str:
    """The first line of an OpenCV error, without the source file OpenCV names."""
    # The Python binding raises SystemError from the cv2.error of a parse failure.
    cause = error.__cause__ if isinstance(error, SystemError) and error.__cause__ else error
    text = str(cause).strip().splitlines()[0] if str(cause).strip() else type(cause).__name__
    return text.split(" error: ", 1)[-1]


def _value(node: "cv2.FileNode", path: str, field: str) -> Any:
    """A FileNode as Python data: dict, list, numpy matrix, int, float, str or None."""
    if node.isMap():
        keys = node.keys()
        if set(keys) == MATRIX_FIELDS:
            try:
                return node.mat()
            except (cv2.error, SystemError) as error:
                raise YamlError(f"{path}: {field}: cannot read rows, cols and data "
                                f"({_opencv_reason(error)})") from None
        return {key: _value(node.getNode(key), path, f"{field}.{key}" if field else key)
                for key in keys}
    if node.isSeq():
        return [_value(node.at(i), path, f"{field}[{i}]") for i in range(node.size())]
    if node.isInt():
        return int(node.real())
    if node.isReal():
        return node.real()
    if node.isString():
        return node.string()
    return None  # an empty value


def load(path: str) -> Dict[str, Any]:
    """The file's top-level map as Python data (see _value). Raises OSError when
    the file cannot be opened, YamlError when it is not cv::FileStorage YAML."""
    with open(path, encoding="utf-8") as stream:  # OSError naming the file, not OpenCV's log line
        first_line = stream.readline().rstrip("\r\n")
    if first_line != HEADER:
        raise YamlError(f"{path}: does not start with {HEADER} (not cv::FileStorage YAML)")
    try:
        storage = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as error:
        raise YamlError(f"{path}: not readable YAML: {_opencv_reason(error)}") from None
    try:
        if not storage.isOpened():
            raise YamlError(f"{path}: cv2.FileStorage cannot open it")
        root = storage.root()
        # Converted while the storage is open: its nodes do not outlive it.
        data = _value(root, path, "")
    finally:
        storage.release()
    if not isinstance(data, dict):
        raise YamlError(f"{path}: the top level is not a map of fields")
    return data

