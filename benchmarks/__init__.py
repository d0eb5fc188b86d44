"""triplex's benchmark suite: ``python -m benchmarks`` (or ``triplex bench``).

1. :mod:`benchmarks.bench_kalman`: the batched Kalman step against filterpy;
2. :mod:`benchmarks.bench_glr_step`: the GLR step against a straightforward recomputation;
2b. :mod:`benchmarks.threading_layer` (``layers``): the mean GLR on numba's OpenMP and TBB
   layers, idle and beside a busy process;
3. :mod:`benchmarks.bench_system`: the whole system against a straightforward reference
   (:mod:`benchmarks.reference`), with peak memory;
4. :mod:`benchmarks.bench_campaign`: a campaign end to end (``run_campaign``) against the
   bare simulations of its batches, and on two workers.

Plus :mod:`benchmarks.bench_compile`: the kernels' first-call compile time, and their load time
from the on-disk cache in a new process. The older scripts (``bench_engines.py``,
``bench_glrt.py``, ``bench_loop.py``, ``bench_servovalve.py``, ``fault_table.py``) run alone.
"""
