"""Numba's on-disk cache, made to notice a change anywhere in femdem's source.

Numba keys a cached kernel on the source file that defines it, and only that file: "cache invalidation fails to
recognize changes in symbols defined in a different file", and module-level constants are frozen in at compile
time (Numba's documented caching limitations). femdem's kernels inline helpers and flags from other modules
(`femdem.coupling.kernels.g_at`, `femdem.dem.prefetch.prefetch_row`, ``CONTRACT``), so after an edit or a
``git pull`` that changes only a helper, the caller's cache would load the old machine code and give other
numbers from the same source (seen here: a stale coupling kernel changed a 50-step trajectory's checksum until
the caches were deleted).

`guard` puts a digest of every ``.py`` file of a package into the cache stamp of each kernel defined in it: any
change to femdem's source recompiles its cached kernels once, on first use. The cache stays where Numba puts it
(``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``). It relies on Numba's locator classes
(``numba.core.caching.CacheImpl._locator_classes``); where they are not as expected it does nothing and says so
in its return value (femdem then has Numba's own invalidation, by file).
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def package_digest(root: str | Path) -> str:
    """SHA-256 over the relative paths and contents of the ``.py`` files under `root`, in sorted order."""
    root = Path(root)
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _inside(path: str, root: Path) -> bool:
    try:
        Path(path).resolve().relative_to(root)
        return True
    except (OSError, ValueError):
        return False


def _locator(base, root: Path, digest: str):
    """`base` (a source-file locator) for the kernels under `root` only, its stamp extended by `digest`."""

    class PackageLocator(base):
        femdem_root = root

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _inside(py_file, root):
                return None                      # not ours: Numba's own locators take it
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return super().get_source_stamp(), digest

    PackageLocator.__name__ = PackageLocator.__qualname__ = f"Package{base.__name__}"
    return PackageLocator


def guard(root: str | Path) -> bool:
    """Make the cached kernels defined under the package directory `root` depend on all of its source.
    Idempotent; returns whether the guard is in place."""
    try:
        from numba.core import caching

        classes = caching.CacheImpl._locator_classes
        mixin = caching._SourceFileBackedLocatorMixin
    except (ImportError, AttributeError):
        return False
    root = Path(root).resolve()
    if any(getattr(c, "femdem_root", None) == root for c in classes):
        return True
    digest = package_digest(root)
    ours = [_locator(c, root, digest) for c in classes if isinstance(c, type) and issubclass(c, mixin)]
    classes[:0] = ours
    return bool(ours)
