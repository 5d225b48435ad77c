"""FE outputs: a ParaView ``.pvd`` + ``.vtu`` series and ``history.csv``.

Each frame carries point data ``displacement`` [m], ``velocity`` [m/s] (the half-step velocity
v(t - dt/2) held by the state), ``alpha`` when the model has bridging weights, and cell data ``stress``
(element average, 6 components in Voigt order xx, yy, zz, yz, xz, xy [Pa]).
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from femdem.fem.explicit import elem_stress_voigt
from femdem.fem.model import FEModel, FEState
from femdem.io.vtk import PvdSeries


class FESeries:
    """``NAME.pvd`` frames of an FE region."""

    def __init__(self, folder: str | os.PathLike, model: FEModel, name: str = "fe"):
        self.model = model
        self.series = PvdSeries(folder, name)
        self._cells = [(model.elem_type.meshio_name, model.elem_nodes)]

    def add(self, state: FEState) -> Path:
        m = self.model
        point_data = {"displacement": state.node_u, "velocity": state.node_v}
        if m.node_alpha is not None:
            point_data["alpha"] = m.node_alpha
        stress = elem_stress_voigt(m, state.node_u)
        path = self.series.add(state.time, m.node_x, self._cells, point_data=point_data,
                               cell_data={"stress": [stress]})
        self.series.close()
        return path

    def close(self) -> Path:
        return self.series.close()


class HistoryCSV:
    """``history.csv`` with a header row; one `row(**values)` per recorded time (same keys every time)."""

    def __init__(self, path: str | os.PathLike, columns: list[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.columns)

    def row(self, **values) -> None:
        self._writer.writerow([f"{float(values[c]):.10g}" for c in self.columns])

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_history(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of a history.csv as float arrays."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}
