"""Identified paths as scipy.signal and python-control systems.

A pole-residue modal path (``model_form`` "pole-residue", ``sysid.modal_frf``) becomes a
continuous state-space model with one output per fitted output: per mode the real block of
(2 Re(r) s - 2 Re(r conj(lambda))) / (s^2 - 2 Re(lambda) s + |lambda|^2) in controllable form,
the ``high`` residual as feedthrough and the ``low`` residual as a double integrator (two
states). Any other path (FIR, or the ZOH/delay modal model of ``modal-oe``) becomes its exact
discrete FIR transfer function at ``fs_hz``.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from sysid.paths import PathModel


def _modal_matrices(model: PathModel):
    outputs = list(model.outputs) or [model.output]
    modes = model.modes
    f = np.asarray(modes["frequency_hz"], float)
    z = np.asarray(modes["damping"], float)
    w = 2 * np.pi * f
    lam = -z * w + 1j * w * np.sqrt(1 - z**2)
    n = 2 * f.size + 2
    a = np.zeros((n, n))
    b = np.zeros((n, 1))
    c = np.zeros((len(outputs), n))
    d = np.zeros((len(outputs), 1))
    for k, lk in enumerate(lam):
        a[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[0.0, 1.0], [-abs(lk) ** 2, 2 * lk.real]]
        b[2 * k + 1, 0] = 1.0
    a[n - 2, n - 1] = 1.0
    b[n - 1, 0] = 1.0
    for o, name in enumerate(outputs):
        r = (np.asarray(modes["residue_re_by_output"][name], float)
             + 1j * np.asarray(modes["residue_im_by_output"][name], float))
        c[o, 0 : n - 2 : 2] = -2 * np.real(r * np.conj(lam))
        c[o, 1 : n - 2 : 2] = 2 * r.real
        c[o, n - 2] = modes["residual_low_by_output"][name]
        d[o, 0] = modes["residual_high_by_output"][name]
    return a, b, c, d


def is_pole_residue(model: PathModel) -> bool:
    """True for the continuous pole-residue modal form.

    Parameters
    ----------
    model : PathModel
        An identified path.

    Returns
    -------
    bool
        Whether ``model`` is a ``modal`` path of ``model_form`` ``"pole-residue"``.
    """
    return model.kind == "modal" and model.model_form == "pole-residue"


def to_scipy(model: PathModel):
    """``scipy.signal.StateSpace`` (continuous, pole-residue paths) or discrete ``dlti`` FIR.

    Parameters
    ----------
    model : PathModel
        An identified path (module docstring for the two forms).

    Returns
    -------
    scipy.signal.StateSpace or scipy.signal.dlti
        The continuous modal state-space model (one output per fitted output), or the FIR
        transfer function with sample time ``1 / fs_hz`` (s).
    """
    if is_pole_residue(model):
        return signal.StateSpace(*_modal_matrices(model))
    taps = np.asarray(model.taps, float)
    return signal.dlti(taps, np.r_[1.0, np.zeros(taps.size - 1)], dt=1 / model.fs_hz)


def to_control(model: PathModel):
    """``control.StateSpace`` (continuous, pole-residue paths) or discrete FIR ``control.tf``.

    Needs the ``control`` package (python-control).

    Parameters
    ----------
    model : PathModel
        An identified path (module docstring for the two forms).

    Returns
    -------
    control.StateSpace or control.TransferFunction
        The system with the path's input and output names; the FIR one with sample time
        ``1 / fs_hz`` (s).
    """
    import control

    if is_pole_residue(model):
        outputs = list(model.outputs) or [model.output]
        return control.ss(*_modal_matrices(model), inputs=[model.input], outputs=outputs)
    taps = np.asarray(model.taps, float)
    return control.tf(taps, np.r_[1.0, np.zeros(taps.size - 1)], 1 / model.fs_hz,
                      inputs=[model.input], outputs=[model.output])
