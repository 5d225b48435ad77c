"""``history.csv``: one row per recorded step, a header naming every column (SI units).

The writer can continue a file (restart): `HistoryWriter(path, columns, keep_until_step=k)` keeps the rows of an
existing file up to step k and appends after them.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np


class HistoryWriter:
    """Rows of floats (17 significant digits) under a fixed header; flushed after every row."""

    def __init__(self, path: str | os.PathLike, columns: list[str], previous: str | os.PathLike | None = None,
                 keep_until_step: int | None = None):
        self.path = Path(path)
        self.columns = list(columns)
        kept = []
        if previous is not None and Path(previous).is_file():
            with open(previous, newline="") as fh:
                rows = list(csv.reader(fh))
            if rows and rows[0] == self.columns:
                i = self.columns.index("step")
                kept = [r for r in rows[1:] if float(r[i]) <= keep_until_step]
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.columns)
        self._writer.writerows(kept)
        self._file.flush()

    def row(self, values: dict) -> None:
        self._writer.writerow([f"{float(values[c]):.17g}" for c in self.columns])
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def read_history(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of a history.csv as float arrays."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}
