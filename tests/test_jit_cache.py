"""`femdem.jit_cache`: a change to any file of the package recompiles its cached kernels (Numba alone sees only
the kernel's own file)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from femdem.jit_cache import guard, package_digest

CALLER = """
from numba import njit
from tinypkg.helper import step

@njit(cache=True)
def kernel(x):
    return step(x)
"""


def _helper(increment: int) -> str:
    return f"from numba import njit\n\n@njit\ndef step(x):\n    return x + {increment}\n"


def _run(tmp: Path, guarded: bool) -> int:
    """kernel(1) in a fresh interpreter (its cache in tinypkg/__pycache__)."""
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(tmp)!r})
        if {guarded}:
            from femdem.jit_cache import guard
            assert guard({str(tmp / 'tinypkg')!r})
        from tinypkg.caller import kernel
        print(kernel(1))
    """)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return int(out.stdout.split()[-1])


def _package(tmp: Path, name: str) -> Path:
    root = tmp / name / "tinypkg"
    root.mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "caller.py").write_text(CALLER)
    (root / "helper.py").write_text(_helper(1))
    return root.parent


def test_a_change_in_another_file_recompiles_the_cached_kernel(tmp_path):
    plain, guarded = _package(tmp_path, "plain"), _package(tmp_path, "guarded")
    assert _run(plain, False) == 2 and _run(guarded, True) == 2        # compiled and cached
    for root in (plain, guarded):
        (root / "tinypkg" / "helper.py").write_text(_helper(2))          # the helper changes, the kernel's file not
    assert _run(guarded, True) == 3
    if _run(plain, False) != 2:
        pytest.skip("this Numba invalidates a cache across files by itself")
    # without the guard the old machine code is loaded: the hazard the guard removes


def test_digest_covers_every_source_file(tmp_path):
    root = _package(tmp_path, "p") / "tinypkg"
    d0 = package_digest(root)
    assert package_digest(root) == d0
    (root / "helper.py").write_text(_helper(3))
    d1 = package_digest(root)
    (root / "sub").mkdir()
    (root / "sub" / "new.py").write_text("x = 1\n")
    assert len({d0, d1, package_digest(root)}) == 3


def test_femdem_kernels_carry_the_package_digest():
    import femdem
    from femdem.coupling.multipliers.exact import _exact_step

    root = Path(femdem.__file__).parent
    locator = _exact_step._cache._impl.locator
    assert locator.get_source_stamp()[1] == package_digest(root)
    assert guard(root)                                                   # idempotent
