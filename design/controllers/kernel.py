"""The one controller kernel every loop calls: it dispatches on the kind code in params[0].

``controller_kernel(state, params, error, reference, frequency_hz) -> command`` (numba njit,
cache=True; NaN for a missing reference or frequency). The benchmark's compiled closed loop, the
runtime loop (``design.runtime.Runtime``) and the controller objects all call this function, so
one compilation serves every controller kind.
"""

from __future__ import annotations

import numba

from design.controllers.broadband import broadband_kernel
from design.controllers.common import P_KIND
from design.controllers.ffpi import ffpi_kernel
from design.controllers.fxlms import fxlms_kernel
from design.controllers.lqg import lqg_kernel
from design.controllers.online import online_kernel


@numba.njit(cache=True)
def controller_kernel(state, params, error, reference, frequency_hz):
    """Run one sample of the controller described by ``params`` (kind code in params[0])."""
    kind = int(params[P_KIND])
    if kind == 1:
        return fxlms_kernel(state, params, error, reference, frequency_hz)
    if kind == 2:
        return online_kernel(state, params, error, reference, frequency_hz)
    if kind == 3:
        return broadband_kernel(state, params, error, reference, frequency_hz)
    if kind == 4:
        return lqg_kernel(state, params, error, reference, frequency_hz)
    if kind == 5:
        return ffpi_kernel(state, params, error, reference, frequency_hz)
    return 0.0
