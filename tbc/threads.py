"""Thread policy for PyTorch and BLAS in tbc processes."""

from __future__ import annotations

import os

_ENV_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def limit_threads(num_threads: int = 1) -> None:
    """Limit PyTorch (and, for child processes, OpenMP/BLAS) to ``num_threads`` threads.

    On a machine with few cores, PyTorch's default intra-op parallelism next to another busy process
    makes small tensor ops 80-200x slower. tbc calls this in every worker process it starts; call it in
    your own main process when you run collectors or several trainings side by side.

    Args:
        num_threads: Threads per process, at least 1.

    Raises:
        ValueError: If ``num_threads`` is not a positive integer.

    Example:
        >>> from tbc.threads import limit_threads
        >>> limit_threads(1)
        >>> import torch
        >>> torch.get_num_threads()
        1
    """
    if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1:
        raise ValueError(f"num_threads must be a positive int, got {num_threads!r}")
    for var in _ENV_VARS:
        os.environ[var] = str(num_threads)
    import torch

    torch.set_num_threads(num_threads)
