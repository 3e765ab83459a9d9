"""One BLAS/OpenMP thread per process, for runs that put one process on each core.

``snakemake -j2`` runs two jobs on the two cores, and the test suite two processes: a
multithreaded BLAS inside each would oversubscribe the cores (measured: validation 4× slower).
The variables must be set before NumPy is first imported, so this module imports nothing
heavy; a variable already set by the user is kept.
"""

from __future__ import annotations

import os

BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """Ask OpenMP, OpenBLAS and MKL for one thread each, in this process and the processes it
    starts (unless the user has set the variable)."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
