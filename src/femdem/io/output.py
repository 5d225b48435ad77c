"""Output folders written atomically, and `summary.json`.

A run writes into a hidden temporary sibling of its output folder and renames it into place only when
complete, so an interrupted or failed run never leaves a folder that looks finished and never destroys
the previous results. Only an earlier femdem output (a folder holding `MARKER` or a summary.json), an empty
folder or a new path is replaced: `check_output_target` refuses a file, a folder that holds the working
directory and any other folder, before anything runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from femdem.errors import InputError

#: written into every output folder: what marks a folder that a later run with the same --out may replace
MARKER = ".femdem-output"


def is_output_dir(path: Path) -> bool:
    """Whether `path` is a folder femdem wrote: its marker, or from before the marker a summary.json (a
    finished run or study) or a run.log beside a case.toml (a run's OUT.failed / OUT.interrupted)."""
    return path.is_dir() and ((path / MARKER).is_file() or (path / "summary.json").is_file()
                              or ((path / "run.log").is_file() and (path / "case.toml").is_file()))


def holds_cwd(path: Path) -> bool:
    """Whether the working directory is `path` or inside it."""
    cwd, path = Path.cwd().resolve(), path.resolve()
    return path == cwd or path in cwd.parents


def check_output_target(target: str | os.PathLike) -> Path:
    """The resolved output folder `target`, or InputError if writing it would destroy what femdem did not write."""
    given, target = target, Path(target).resolve()
    if target.exists() and not target.is_dir():
        raise InputError(f"--out {given}: is a file; femdem writes a folder of results there (give another --out)")
    if holds_cwd(target):
        raise InputError(f"--out {given}: holds the current folder, and an output folder is replaced as a whole "
                         "(give a new folder, or an earlier output's)")
    if target.is_dir() and not is_output_dir(target) and any(target.iterdir()):
        raise InputError(f"--out {given}: is a folder that femdem did not write (no {MARKER} or summary.json); "
                         "an output folder is replaced as a whole (give a new folder, or an earlier output's)")
    return target


def make_parents(path: Path) -> list[Path]:
    """Create the missing ancestors of `path`; returns those created, deepest first (for `remove_empty`)."""
    missing = [p for p in path.parents if not p.exists()]
    path.parent.mkdir(parents=True, exist_ok=True)
    return missing


def remove_empty(folders: list[Path]) -> None:
    """Remove the folders `make_parents` created, deepest first, as long as they are empty."""
    for p in folders:
        try:
            p.rmdir()
        except OSError:
            return


def new_tmp_dir(target: Path) -> Path:
    """A hidden temporary sibling of `target`, with the usual permissions (mkdtemp's are owner-only) and the
    marker of an output folder."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    umask = os.umask(0o022)
    os.umask(umask)
    tmp.chmod((0o777 & ~umask) | (tmp.stat().st_mode & stat.S_ISGID))     # keep a shared folder's setgid
    (tmp / MARKER).write_text("written by femdem; a later run with the same --out replaces this folder\n")
    return tmp


@contextlib.contextmanager
def atomic_output_dir(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh temporary folder that replaces `target` on success (`check_output_target` first).

    On an exception the temporary folder, and the parent folders made for it, are removed and `target` is left
    untouched.
    """
    target = check_output_target(target)
    made = make_parents(target)
    tmp = new_tmp_dir(target)
    try:
        yield tmp
        repoint(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        remove_empty(made)
        raise
    replace_dir(tmp, target)


#: the files of a finished folder that may name files inside it by absolute path (a study's runs: their resolved
#: case names the study's packing.txt)
REPOINTED = ("case.toml", "summary.json")


def repoint(tmp: Path, target: Path) -> None:
    """Rewrite the absolute paths into `tmp` that the folder's `REPOINTED` files hold as paths into `target`, where
    the folder is about to move (so that a study's `dem/case.toml` reruns from the study's folder)."""
    old, new = str(Path(tmp).resolve()), str(Path(target).resolve())
    for path in Path(tmp).rglob("*"):
        if path.name in REPOINTED and path.is_file():
            text = path.read_text()
            if old in text:
                path.write_text(text.replace(old + os.sep, new + os.sep).replace(old + '"', new + '"'))


def replace_dir(tmp: Path, target: Path) -> None:
    """Move the finished folder `tmp` to `target`, replacing an earlier `target` only once `tmp` is in place."""
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        os.replace(target, old / target.name)
    os.replace(tmp, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: str | os.PathLike, data: dict) -> None:
    """Write `data` (numpy scalars and arrays allowed) as indented JSON."""
    Path(path).write_text(json.dumps(_jsonable(data), indent=2, sort_keys=False) + "\n")


def write_summary(folder: str | os.PathLike, summary: dict) -> Path:
    """Write `summary.json` into `folder` and return its path."""
    path = Path(folder) / "summary.json"
    write_json(path, summary)
    return path
