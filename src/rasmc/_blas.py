"""One BLAS thread per process for the command line (imported before numpy by ``rasmc.cli``).

The matrices of this project are small (a regressor has at most a few hundred columns). A
BLAS thread pool costs more than it gives there, and on a busy 2-core machine its first
call can take most of a second (the QR of xarm7's sampled regressor: 0.8 s with two
OpenBLAS threads, 8 ms with one). The variables are only set where the user has not set
them, and only take effect if numpy is not imported yet. A library user chooses for
themselves (e.g. ``OPENBLAS_NUM_THREADS=1`` or ``threadpoolctl``).
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
