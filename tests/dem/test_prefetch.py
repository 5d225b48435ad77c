"""`prefetch_row` is a hint: the LLVM intrinsic is found and emitted, and results do not change."""

import platform

import numpy as np
from numba import njit

from femdem.dem.prefetch import intrinsic_name, prefetch_row


@njit
def _gather_sum(a, b, rows, ahead):
    """sum over k of a[rows[k], 0] + a[rows[k], 2] + b[rows[k]], prefetching rows `ahead` of k (a 2-D, b 1-D)."""
    s = 0.0
    for k in range(rows.shape[0]):
        if k + ahead < rows.shape[0]:
            prefetch_row(a, rows[k + ahead])
            prefetch_row(b, rows[k + ahead])
        s += a[rows[k], 0] + a[rows[k], 2] + b[rows[k]]
    return s


def _expected(a, b, rows):
    s = 0.0
    for r in rows:
        s += a[r, 0] + a[r, 2] + b[r]
    return s


def test_prefetch_changes_no_result():
    rng = np.random.default_rng(3)
    a = rng.random((5000, 3))
    b = rng.random(5000)
    rows = rng.integers(0, len(a), 20000)
    assert _gather_sum(a, b, rows, 16) == _expected(a, b, rows)
    # rows past the end of the array are never asked for; an empty array compiles and runs
    assert _gather_sum(a, b, rows[:5], 16) == _expected(a, b, rows[:5])
    assert _gather_sum(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64), 16) == 0.0


def test_prefetch_instruction_is_emitted():
    # on the CPUs femdem is benchmarked on (x86-64, arm64) LLVM knows the intrinsic under one of its names
    assert intrinsic_name() is not None
    _gather_sum(np.zeros((10, 3)), np.zeros(10), np.zeros(4, np.int64), 2)
    asm = _gather_sum.inspect_asm(_gather_sum.signatures[0]).lower()
    machine = platform.machine().lower()
    if machine in ("x86_64", "amd64"):
        assert asm.count("prefetcht0") >= 2            # the 2-D and the 1-D array
    elif machine in ("arm64", "aarch64"):
        assert "prfm" in asm
