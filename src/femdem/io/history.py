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


def plot_history(csv_path: str | os.PathLike, png_path: str | os.PathLike) -> Path | None:
    """Plot every column of a history file against time ``t`` into one PNG (energies share one panel).

    Returns the PNG path, or None when the file has fewer than two rows.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 3:
        return None
    header, data = rows[0], np.array(rows[1:], dtype=float)
    tcol = header.index("t") if "t" in header else header.index("time")
    t = data[:, tcol]
    skip = {"t", "time", "step"}
    energies = [i for i, c in enumerate(header) if "energy" in c and c not in skip]
    others = [i for i, c in enumerate(header) if "energy" not in c and c not in skip]
    panels = ([energies] if energies else []) + [[i] for i in others[:11]]
    ncol = 2 if len(panels) > 1 else 1
    nrow = (len(panels) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(6 * ncol, 2.6 * nrow), squeeze=False)
    for ax, cols in zip(axes.ravel(), panels):
        for i in cols:
            ax.plot(t, data[:, i], lw=1.2, label=header[i])
        ax.set_xlabel("t [s]")
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4))
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return Path(png_path)
