"""The one controller kernel every loop calls: it dispatches on the kind code in params[0].

``controller_kernel(state, params, error, reference, frequency_hz) -> command`` (numba njit,
cache=True; NaN for a missing reference or frequency). The benchmark's compiled closed loop, the
runtime loop (``design.runtime.Runtime``) and the controller objects call this function for
the built-in kinds (:data:`BUILTIN_CODES`), so one cached compilation serves them all. A kind
registered from outside this package keeps its own kernel (``ControllerKind.kernel``), which
the loops take as an argument (compiled once per process, not cached).
"""

from __future__ import annotations

from design.controllers import broadband, ffpi, fxlms, lqg, online
from design.controllers.common import P_KIND
from seatbase.kernel_cache import cached_kernel

BUILTIN_CODES = (fxlms.CODE, online.CODE, broadband.CODE, lqg.CODE, ffpi.CODE)


@cached_kernel()
def controller_kernel(state, params, error, reference, frequency_hz):
    """Run one sample of the built-in controller described by ``params`` (code in params[0])."""
    kind = int(params[P_KIND])
    if kind == fxlms.CODE:
        return fxlms.fxlms_kernel(state, params, error, reference, frequency_hz)
    if kind == online.CODE:
        return online.online_kernel(state, params, error, reference, frequency_hz)
    if kind == broadband.CODE:
        return broadband.broadband_kernel(state, params, error, reference, frequency_hz)
    if kind == lqg.CODE:
        return lqg.lqg_kernel(state, params, error, reference, frequency_hz)
    if kind == ffpi.CODE:
        return ffpi.ffpi_kernel(state, params, error, reference, frequency_hz)
    return 0.0
