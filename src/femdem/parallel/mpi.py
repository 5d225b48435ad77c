"""MPI for femdem: the optional mpi4py, how many ranks this process was launched with, one-line errors.

femdem runs without MPI; `mpiexec -n N ...` needs the optional extra ``femdem[mpi]`` (mpi4py and the ``mpich``
wheel, both from the package registry). `launched_ranks()` reads the launcher's environment (MPICH/Hydra's
``PMI_SIZE``, Open MPI's ``OMPI_COMM_WORLD_SIZE``, PMIx's ``PMIX_SIZE``...), so that a run under several ranks
without mpi4py says how to install it instead of running N copies of the same serial job.
"""

from __future__ import annotations

import os

from femdem.errors import InputError

#: environment variables in which MPI launchers give the number of ranks, and this process's rank
SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS", "MV2_COMM_WORLD_SIZE")
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "MPI_LOCALRANKID", "MV2_COMM_WORLD_RANK")

INSTALL = "python -m pip install 'femdem[mpi]'"


def launched_ranks(environ=None) -> int:
    """The number of ranks the launcher started (1 when not under an MPI launcher)."""
    env = os.environ if environ is None else environ
    for name in SIZE_VARIABLES:
        value = env.get(name, "")
        if value.strip().isdigit():
            return max(int(value), 1)
    return 1


def launched_rank(environ=None) -> int:
    """This process's rank as the launcher numbered it (0 when not under an MPI launcher)."""
    env = os.environ if environ is None else environ
    for name in RANK_VARIABLES:
        value = env.get(name, "")
        if value.strip().isdigit():
            return int(value)
    return 0


def one_process_only(command: str) -> InputError | None:
    """The error of a command that runs on one process when this process is one of several ranks (None when it
    is alone)."""
    n = launched_ranks()
    if n <= 1:
        return None
    return InputError(f"{command} runs on one process today (on several ranks: `femdem run` of a DEM-only case, "
                      f"`femdem bench dem`); started as one of {n} ranks: run it without mpiexec")


def abort_others() -> None:
    """After an unexpected error on one of several ranks: print it and abort every rank (the others would wait
    in their next exchange for ever). Nothing when this process is alone or MPI is not started."""
    import sys
    import traceback

    if launched_ranks() <= 1 or "mpi4py.MPI" not in sys.modules:
        return
    from mpi4py import MPI

    if MPI.Is_initialized() and not MPI.Is_finalized():
        traceback.print_exc()
        sys.stderr.flush()
        MPI.COMM_WORLD.Abort(1)


def have_mpi4py() -> bool:
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return False
    return True


def world():
    """mpi4py's COMM_WORLD; InputError (one line) when mpi4py is missing."""
    try:
        from mpi4py import MPI
    except ImportError:
        raise InputError(f"MPI: mpi4py is not installed; install it with {INSTALL}") from None
    return MPI.COMM_WORLD


def world_or_none():
    """COMM_WORLD when this process runs under several ranks, None for a serial run (MPI is then not even
    started); InputError when it runs under several ranks without mpi4py, or with an MPI that sees another number
    of ranks than the launcher started (N copies of a serial run would write over one another)."""
    n = launched_ranks()
    if n > 1 and not have_mpi4py():
        raise InputError(f"MPI: started as one of {n} ranks but mpi4py is not installed; install it with "
                         f"{INSTALL}")
    if n <= 1:
        return None
    comm = world()
    if comm.Get_size() != n:
        raise InputError(f"MPI: started as one of {n} ranks but MPI sees {comm.Get_size()}: mpiexec and mpi4py use "
                         "different MPI libraries (use the mpiexec installed with femdem[mpi], beside this python)")
    return comm
