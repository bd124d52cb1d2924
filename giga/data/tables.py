"""Reading the plain-text files datasets ship: numeric tables and ``KEY: values`` calibration rows.

Every parse error becomes a ``DatasetError`` that names the file, the line and the expected layout.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from giga.errors import DatasetError


def _content_lines(path: Path) -> Iterator[tuple[int, str]]:
    """(line number, stripped text) of the lines that are neither blank nor ``#`` comments."""
    for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        line = line.strip()
        if line and not line.startswith("#"):
            yield n, line


def read_rows(path: Path, ncols: int, layout: str, sep: str | None = None, at_least: bool = False) -> list[list[str]]:
    """The fields of each content line; each line must have ``ncols`` fields (or more, ``at_least``)."""
    rows = []
    for n, line in _content_lines(path):
        fields = [f.strip() for f in line.split(sep)]
        if len(fields) < ncols or (len(fields) > ncols and not at_least):
            raise DatasetError(f"{path} line {n}: expected {layout}, got {line!r}")
        rows.append(fields)
    return rows


def read_numbers(path: Path, ncols: int, layout: str, sep: str | None = None, at_least: bool = False) -> np.ndarray:
    """[N, ncols] float64 of a numeric table (extra columns dropped when ``at_least``)."""
    values = []
    for n, line in _content_lines(path):
        fields = line.split(sep)
        try:
            row = [float(f) for f in fields]
        except ValueError:
            raise DatasetError(f"{path} line {n}: expected {layout}, got non-numbers in {line!r}") from None
        if len(row) < ncols or (len(row) > ncols and not at_least):
            raise DatasetError(f"{path} line {n}: expected {layout}, got {len(row)} values")
        values.append(row[:ncols])
    return np.array(values, dtype=np.float64).reshape(-1, ncols)


def line_numbers(path: Path) -> np.ndarray:
    """[N] 1-based line numbers of the rows ``read_numbers`` returns: its content lines, in order."""
    return np.array([n for n, _ in _content_lines(path)], dtype=np.int64)


def read_calib_rows(path: Path) -> dict[str, str]:
    """``KEY: values`` lines of a calibration file (KITTI ``calib.txt``, KITTI-360 ``perspective.txt``)."""
    rows = {}
    for n, line in _content_lines(path):
        key, colon, values = line.partition(":")
        if not colon:
            raise DatasetError(f"{path} line {n}: expected 'KEY: values', got {line!r}")
        rows[key.strip()] = values
    return rows


def calib_matrix(rows: dict[str, str], key: str, shape: tuple[int, int], path: Path) -> np.ndarray:
    """The row ``key`` of ``read_calib_rows`` as a float64 matrix of ``shape``."""
    size = shape[0] * shape[1]
    if key not in rows:
        raise DatasetError(f"{path} has no {key} row: it needs a line '{key}: <{size} numbers>'")
    try:
        values = [float(v) for v in rows[key].split()]
    except ValueError:
        raise DatasetError(f"{path}: row {key} holds non-numbers: it must be {size} numbers") from None
    if len(values) != size:
        raise DatasetError(f"{path}: row {key} has {len(values)} values but must have {size} ({shape[0]}x{shape[1]})")
    return np.array(values, dtype=np.float64).reshape(shape)


def read_file_list(path: Path, sep: str | None = None) -> tuple[np.ndarray, list[str]]:
    """Times (as written) and file names of a ``timestamp filename`` list (TUM ``rgb.txt``, EuRoC ``data.csv``)."""
    layout = f"'timestamp{sep or ' '}filename'"
    rows = read_rows(path, 2, layout, sep=sep)
    if not rows:
        raise DatasetError(f"{path} lists no frames: each line must be {layout}")
    try:
        times = np.array([float(r[0]) for r in rows])
    except ValueError:
        raise DatasetError(f"{path}: a timestamp is not a number: each line must be {layout}") from None
    return times, [r[1] for r in rows]
