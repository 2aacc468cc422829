"""archwalk: a first-person walkthrough viewer for architectural models."""

__version__ = "0.1.0"

# before any numba kernel runs: numba's BLAS probe would load scipy.linalg (17 MiB, 250 modules)
from archwalk import numba_blas_probe as _numba_blas_probe  # noqa: E402

_numba_blas_probe.install()
