"""Checkpoints: the full time-varying state of a run in one versioned ``.npz`` file, written atomically.

Layout (NumPy ``.npz``, no pickles)::

    format          "femdem-checkpoint"
    version         1 (FORMAT_VERSION); a reader refuses other versions with a clear message
    step, time      steps done and simulated time t [s]
    case            the resolved case (TOML text) the run was started from
    dem/state/*     DEMState: particle_x, particle_v, particle_omega, particle_theta, link_state, link_kappa,
                    link_slip, link_fs, link_normal, link_mr, time, step
    dem/contacts/*  ContactSet: pairs, shear history fs, normal, kappa, slip, state, x_build (Verlet reference), ...
    dem/model/*     particle_x0, particle_radius, volume: the packing, so a restart rebuilds identical links,
                    the same stable step and the same contact search
    dem/dt          the time step [s]
    fem/state/*     node_u, node_v (half step), time;  fem/dt
    */energy_watch  rows seen and largest energy of the runaway check

The run loop draws no random numbers (a generated packing is a deterministic function of its seed, which is in
the case), so there is no generator state to keep. The coupling and the impactor, when they exist, add their
own keys (``coupling/*`` for the multiplier state, ``impactor/*``) and bump the version if a key changes meaning.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from femdem.errors import InputError

FORMAT = "femdem-checkpoint"
FORMAT_VERSION = 1


def write_checkpoint(path: str | os.PathLike, arrays: dict, *, step: int, time: float, case_text: str) -> Path:
    """Write `arrays` plus the header atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    data = {"format": np.array(FORMAT), "version": np.array(FORMAT_VERSION), "step": np.array(int(step)),
            "time": np.array(float(time)), "case": np.array(case_text)}
    data.update({k: np.asarray(v) for k, v in arrays.items()})
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def read_checkpoint(path: str | os.PathLike) -> dict:
    """All arrays of a checkpoint (loaded into memory); `InputError` for a missing, foreign or other-version file."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: checkpoint file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"{path}: not a femdem checkpoint ({exc.__class__.__name__})") from None
    if str(data.get("format", "")) != FORMAT:
        raise InputError(f"{path}: not a femdem checkpoint (no format header)")
    version = int(data["version"])
    if version != FORMAT_VERSION:
        raise InputError(f"{path}: checkpoint format version {version}; this femdem reads version {FORMAT_VERSION}")
    return data
