"""ParaView time series: one ``.vtu`` per output time (written by meshio) and a ``.pvd`` index.

Usage::

    series = PvdSeries(outdir, "particles")
    series.add(t, points, cells=[("vertex", ids)], point_data={"radius": r, "velocity": v})
    series.close()      # writes particles.pvd listing every frame
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np


def vertex_cells(n_points: int) -> list[tuple[str, np.ndarray]]:
    """One VTK vertex cell per point, so ParaView shows point clouds (spheres via the Glyph filter)."""
    return [("vertex", np.arange(n_points, dtype=np.int64).reshape(-1, 1))]


class PvdSeries:
    """A ``NAME.pvd`` collection of ``NAME_00000.vtu`` frames in `folder`."""

    def __init__(self, folder: str | os.PathLike, name: str):
        self.folder = Path(folder)
        self.name = name
        self.frames: list[tuple[float, str]] = []
        self.folder.mkdir(parents=True, exist_ok=True)

    def add(self, time: float, points: np.ndarray, cells=None, point_data=None, cell_data=None) -> Path:
        """Write one frame at simulated `time` [s] and return its path."""
        points = np.ascontiguousarray(points, dtype=np.float64)
        cells = cells if cells is not None else vertex_cells(len(points))
        fname = f"{self.name}_{len(self.frames):05d}.vtu"
        mesh = meshio.Mesh(points, cells, point_data=point_data or {}, cell_data=cell_data or {})
        meshio.write(self.folder / fname, mesh, binary=True)
        self.frames.append((float(time), fname))
        return self.folder / fname

    def close(self) -> Path:
        """Write the ``.pvd`` index (also safe to call after every frame)."""
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, fname in self.frames:
            lines.append(f'    <DataSet timestep="{t:.9g}" group="" part="0" file={quoteattr(fname)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        path = self.folder / f"{self.name}.pvd"
        path.write_text("\n".join(lines))
        return path
