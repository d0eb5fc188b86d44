"""numba's threading layer: Intel TBB where its wheel is installed, else numba's default.

The batched engine's GLR kernels run their rows in parallel (``numba.prange``). Under GNU
OpenMP, the layer numba finds on a machine without TBB, every parallel region ends at a barrier
that waits for each thread's static share: while another process holds one of two cores, the
master waits for a thread the kernel has descheduled, and a step costs more than on one thread.
TBB's scheduler steals the share of a late thread instead. Measured by
``python benchmarks/threading_layer.py`` (the mean GLR, W = 50, p = 1, B = 10,000, each layer in
its own interpreter, idle and beside a busy process): the same speed idle, and under load the
cost of one core's worth instead of a multiple of it (the numbers are in the issue 20 note and
the benchmark's output). Rows are independent, so every layer gives the same bits
(``tests/test_kernels.py`` runs the kernels on one thread and on three).

pip's ``tbb`` wheel puts ``libtbb.so.12`` in ``<prefix>/lib``, which the dynamic loader does not
search, so numba's TBB pool (``numba/np/ufunc/tbbpool``, which needs ``libtbb.so.12`` and has no
run path) cannot load and numba falls back to OpenMP silently. :func:`load_tbb` loads the
library by its path, globally, before numba's first parallel kernel: the loader then resolves
the pool's dependency to the library already loaded (it matches by soname). Loading it chooses
nothing: numba's own order (``NUMBA_THREADING_LAYER``, default: TBB, then OpenMP, then its work
queue) still decides, so ``NUMBA_THREADING_LAYER=omp`` runs on OpenMP as before; a platform
without the wheel is left as it was.
"""

from __future__ import annotations

import ctypes
import os
from importlib import metadata

__all__ = ["load_tbb"]

_LIB = "libtbb.so.12"


def load_tbb() -> str | None:
    """Load the ``tbb`` wheel's ``libtbb.so.12`` globally (see the module docstring); its path,
    or ``None`` when the wheel is absent or the library does not load."""
    try:
        files = metadata.distribution("tbb").files or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == _LIB:
            path = os.path.realpath(f.locate())
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            except OSError:
                return None
            return path
    return None


LOADED = load_tbb()
"""The TBB library loaded when :mod:`triplex` was imported (its path), or ``None``."""
