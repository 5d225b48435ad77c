"""Thread count per kernel call: small problems run on one thread.

A parallel kernel ends with a barrier; for a few thousand items the work per thread is shorter than the cost of
waking the threads, and on a machine whose cores are shared with other jobs one descheduled worker holds the
barrier for a whole time slice (measured here: 10 000 steps of a 125-sphere block took minutes at load 4 with
2 threads, seconds with 1). Results do not depend on the thread count (per-item kernels, CSR gathers).
"""

from __future__ import annotations

import contextlib

from numba import get_num_threads, set_num_threads

SERIAL_BELOW = 20_000   # work items (links + particles) under which a step runs on one thread


@contextlib.contextmanager
def threads_for(work_items: int):
    """Run the enclosed kernel calls on one thread when `work_items` < SERIAL_BELOW."""
    if work_items >= SERIAL_BELOW:
        yield
        return
    saved = get_num_threads()
    if saved == 1:
        yield
        return
    set_num_threads(1)
    try:
        yield
    finally:
        set_num_threads(saved)
