"""Process-wide thread settings of the numerical libraries.

The loop's matrices are small (tens of rows, one washout period at a time); a multithreaded
BLAS hands such products to worker threads, and on shared cores those threads wait for a core
each call, which makes a step tens of times slower than on one thread. Every process the product
starts (the command line, workers) runs its BLAS on one thread through
:func:`single_threaded_blas`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """One BLAS thread in every BLAS library of the process while the context is open.

    ``threadpoolctl`` only reaches libraries already loaded, so NumPy's and SciPy's (each
    wheel bundles its own OpenBLAS) are loaded first; the previous limits come back on exit.
    """
    import numpy  # noqa: F401 - loads NumPy's BLAS
    import scipy.linalg  # noqa: F401 - loads SciPy's BLAS
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
