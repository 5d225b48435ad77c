"""Mesh import and export through meshio (gmsh ``.msh`` 2.2/4.1, VTU, Abaqus ``.inp``, ...).

`read_mesh` keeps the volume cells (hexahedron -> hex8, tetra -> tet4; one family per mesh), ignores lower
dimensional cells (gmsh files carry their boundary lines, triangles and quads for physical groups), drops
nodes no element uses (gmsh geometry points), and validates the elements (inverted or degenerate ones are
named by their index in the returned mesh). Every problem is an InputError naming the file.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import numpy as np

from femdem.errors import InputError
from femdem.fem.elements import ElementType
from femdem.fem.geometry import check_elements
from femdem.fem.mesh import Mesh, _compact

#: cells of dimension < 3 that a volume mesh file may carry and that are skipped
_LOWER_DIM = {"vertex", "line", "line3", "triangle", "triangle6", "quad", "quad8", "quad9", "polygon"}


def read_mesh(path: str | os.PathLike) -> Mesh:
    """Read a hex8 or tet4 volume mesh [m]; the format follows the file extension (meshio)."""
    import meshio

    path = Path(path)
    name = path.name or str(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a mesh file")
    if not path.is_file():
        raise InputError(f"{name}: no such mesh file ({path})")
    chatter = io.StringIO()
    try:
        # meshio prints its own error and calls sys.exit when no reader accepts the file: keep it quiet
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            raw = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types (ReadError, KeyError, ValueError...)
        text = str(exc).strip() if not isinstance(exc, SystemExit) else ""
        text = text or chatter.getvalue().strip() or type(exc).__name__
        reason = " ".join(text.split()).removeprefix("Error:").strip().replace(str(path), name)
        raise InputError(f"{name}: cannot read mesh: {reason}") from None
    kinds: dict[ElementType, list[np.ndarray]] = {}
    for block in raw.cells:
        et = ElementType.from_meshio(block.type)
        if et is not None:
            kinds.setdefault(et, []).append(np.asarray(block.data, dtype=np.int64))
        elif block.type not in _LOWER_DIM:
            raise InputError(f"{name}: cell type {block.type!r} is not supported (only hexahedron = hex8 and "
                             "tetra = tet4)")
    if not kinds:
        raise InputError(f"{name}: no hexahedron or tetra cells in the file")
    if len(kinds) > 1:
        raise InputError(f"{name}: mixes hexahedron and tetra cells: one element type per mesh")
    (et, blocks), = kinds.items()
    node_x = np.asarray(raw.points, dtype=np.float64)
    if node_x.ndim != 2 or node_x.shape[1] not in (2, 3):
        raise InputError(f"{name}: points have shape {node_x.shape}: need 3 coordinates")
    if node_x.shape[1] == 2:
        node_x = np.hstack([node_x, np.zeros((len(node_x), 1))])
    elem_nodes = np.concatenate(blocks)
    if len(elem_nodes) and (elem_nodes.min() < 0 or elem_nodes.max() >= len(node_x)):
        raise InputError(f"{name}: a cell refers to a point outside 0..{len(node_x) - 1}")
    mesh, _ = _compact(node_x, elem_nodes, et, name)
    check_elements(mesh)
    return mesh


def write_mesh(path: str | os.PathLike, mesh: Mesh, file_format: str | None = None, **kwargs) -> None:
    """Write `mesh` with meshio (e.g. ``file_format="gmsh22"`` or ``"gmsh"`` for 4.1, ``"vtu"``,
    ``"abaqus"``); extra keyword arguments go to ``meshio.write``."""
    import meshio

    out = meshio.Mesh(mesh.node_x, [(mesh.elem_type.meshio_name, mesh.elem_nodes)])
    meshio.write(path, out, file_format=file_format, **kwargs)
