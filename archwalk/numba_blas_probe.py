"""numba's BLAS probe, answered without loading scipy.linalg (installed by ``archwalk/__init__``).

When numba's CPU target first loads its registries (the first kernel call or load from its disk
cache), ``numba.np.arraymath`` runs ``_check_blas``: ``import scipy.linalg.cython_blas``, which
imports all of ``scipy.linalg`` and with it ``numpy.testing``, ``numpy.f2py``, ``unittest``,
``pydoc``, ...: about 250 modules and 17 MiB resident in every process that runs a kernel (the
viewer's collision preparation included), two thirds of a second of import.  The probe's answer
decides one thing only: whether numba's ``np.correlate`` / ``np.convolve`` take their inner
products from BLAS or from a loop (numba 0.68, ``arraymath._get_inner_prod``); no kernel of
archwalk calls either.  `install` puts a finder first on ``sys.meta_path`` that refuses
``scipy.linalg`` to that probe alone, so numba answers as on a machine without scipy.  Every
other import of ``scipy.linalg`` goes on as usual — ``np.dot`` and ``np.linalg`` in a kernel
import it when they are compiled (``numba.np.linalg.ensure_blas`` / ``ensure_lapack``), and so
does trimesh.
"""

from __future__ import annotations

import sys

_PROBE_MODULE = "numba.np.arraymath"
_PROBE_FUNCTION = "_check_blas"
_REFUSED = "scipy.linalg"
_MAX_FRAMES = 40     # the probe is a handful of import-machinery frames above the finder


def _called_from_probe() -> bool:
    frame = sys._getframe(2)
    for _ in range(_MAX_FRAMES):
        if frame is None:
            return False
        if (frame.f_code.co_name == _PROBE_FUNCTION
                and frame.f_globals.get("__name__") == _PROBE_MODULE):
            return True
        frame = frame.f_back
    return False


class RefuseScipyToNumbasProbe:
    """A meta-path finder: ``scipy.linalg`` is not found for numba's ``_check_blas`` (an
    ImportError, which the probe reads as "no BLAS") unless it is loaded already (then there is
    nothing to save, and numba finds it); it finds nothing else itself."""

    def find_spec(self, name, path=None, target=None):
        if name == _REFUSED and _REFUSED not in sys.modules and _called_from_probe():
            raise ModuleNotFoundError(f"{_REFUSED} is not loaded for numba's BLAS probe",
                                      name=name)
        return None


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, RefuseScipyToNumbasProbe) for f in sys.meta_path):
        sys.meta_path.insert(0, RefuseScipyToNumbasProbe())
