#!/usr/bin/env bash
# The test suite as another CPU would run it: numpy's SIMD dispatch limited to its baseline
# (NPY_DISABLE_CPU_FEATURES), OpenBLAS's oldest x86-64 kernels (OPENBLAS_CORETYPE=Prescott) and
# numba compiling for a generic CPU (NUMBA_CPU_NAME=generic, into a cache of its own). A test
# that depends on the last bits of a floating-point library kernel (a signed zero, a summation
# order, a BLAS or LAPACK choice) fails here where it passes on the machine's own kernels.
# Usage: tools/other-cpus.sh [PYTEST ARGS...]   (from the project root; about as long as the suite)
set -euo pipefail
cd "$(dirname "$0")/.."
features=$(python - <<'PY'
import numpy as np
try:
    from numpy._core._multiarray_umath import __cpu_dispatch__ as d
except ImportError:  # numpy < 2
    from numpy.core._multiarray_umath import __cpu_dispatch__ as d
print(" ".join(d))
PY
)
cache=$(mktemp -d /tmp/triplex-numba-generic.XXXXXX)
trap 'rm -rf "$cache"' EXIT
echo "numpy dispatch disabled: ${features:-none}; OpenBLAS Prescott; numba generic (cache $cache)"
NPY_DISABLE_CPU_FEATURES="$features" OPENBLAS_CORETYPE=Prescott NUMBA_CPU_NAME=generic \
  NUMBA_CACHE_DIR="$cache" python -m pytest -p no:cacheprovider "$@"
