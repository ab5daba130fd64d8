"""The runtime loop: a CONTROLLER.json loaded and stepped sample by sample.

``rt = Runtime.load("CONTROLLER.json")``, then per sample
``u = rt.step(error, reference=None, frequency_hz=None)`` (error: the error accelerometer;
reference: the base accelerometer where the controller uses one; frequency_hz: a measured
fundamental where the controller tracks one), ``rt.reset()``, ``rt.config`` and
``rt.watchdog_events`` (since the last reset). The command is in the unit of the S
identification input. ``Runtime`` wraps the same :class:`design.controllers.Controller` and the
same numba kernel that the benchmark's compiled closed loop calls (for a kind registered outside
this package, its own kernel through an uncached loop).

Every kind runs the one array kernel ``kernel(state, params, errors, reference,
frequency_hz, commands_out)``; a single-channel kind is its (1, 1) case, so ``rt.step`` is
``rt.step_multichannel`` with one error and one command. A multichannel controller
(``fxlms-mc``, ``fxlms-mc-online``, ``fxlms-broadband-mc``, ``lqg-mc``) runs sample by sample
with ``commands = rt.step_multichannel(errors, reference=None, frequency_hz=None)`` ((n_err,)
in, (n_cmd,) out, in the order of ``rt.channel_names``), and ``rt.run`` takes (n, n_err)
errors and (n, n_ref) references and returns (n, n_cmd) commands.
"""

from __future__ import annotations

import os

import numba
import numpy as np

from design.controllers import Controller
from design.controllers.controller_dispatch import controller_kernel
from design.export import load_controller
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel


@cached_kernel()
def _run(state, params, errors, reference, frequency_hz, out):
    for n in range(errors.shape[0]):
        controller_kernel(state, params, errors[n], reference[n], frequency_hz[n], out[n])


@numba.njit
def _run_generic(kernel, state, params, errors, reference, frequency_hz, out):
    for n in range(errors.shape[0]):
        kernel(state, params, errors[n], reference[n], frequency_hz[n], out[n])


class Runtime:
    """A controller ready to run, from a CONTROLLER.json or an in-memory controller."""

    def __init__(self, controller: Controller):
        self.controller = controller

    @classmethod
    def load(cls, path: str | os.PathLike) -> Runtime:
        """Load and validate a CONTROLLER.json (InputError naming the field if it is bad)."""
        return cls(load_controller(path))

    @property
    def config(self) -> dict:
        """The controller's description (the CONTROLLER.json document)."""
        return self.controller.config

    @property
    def watchdog_events(self) -> int:
        """Watchdog events since the last reset."""
        return self.controller.watchdog_events

    @property
    def fs_hz(self) -> float:
        """Sampling rate (Hz) the controller was designed for."""
        return self.controller.fs_hz

    def step(self, error: float, reference: float | None = None,
             frequency_hz: float | None = None) -> float:
        """Run one sample; return the limited command."""
        return self.controller.step(error, reference, frequency_hz)

    def step_multichannel(self, errors, reference=None, frequency_hz: float | None = None
                          ) -> np.ndarray:
        """Run one sample of a multichannel controller: (n_err,) errors -> (n_cmd,) commands."""
        return self.controller.step_multichannel(errors, reference, frequency_hz)

    @property
    def channel_names(self) -> dict:
        """A multichannel controller's error and command names (``errors``, ``commands``)."""
        return dict(getattr(self.controller, "channel_names", {}))

    def reset(self) -> None:
        """Back to the initial state (weights, S_hat, noise seed, counters)."""
        self.controller.reset()

    def run(self, error, reference=None, frequency_hz=None) -> np.ndarray:
        """Step through whole arrays (open loop, e.g. a recorded run); return the commands:
        (n, n_err) errors and (n, n_ref) references -> (n, n_cmd); a (1, 1) controller also
        takes (n,) errors and references and then returns (n,)."""
        c = self.controller
        n_err, n_cmd = c.channel_counts
        e = np.ascontiguousarray(error, dtype=float)
        flat = e.ndim == 1 and (n_err, n_cmd) == (1, 1)
        if flat:
            e = e[:, None]
        if e.ndim != 2 or e.shape[1] != n_err:
            raise InputError(f"errors: expected an (n, {n_err}) array, got shape {e.shape}")
        n = e.shape[0]
        r = (np.zeros((n, 0)) if reference is None
             else np.ascontiguousarray(reference, dtype=float).reshape(n, -1))
        f = (np.full(n, np.nan) if frequency_hz is None
             else np.ascontiguousarray(frequency_hz, dtype=float))
        if f.shape != (n,):
            raise InputError(f"frequency_hz: expected shape ({n},), got {f.shape}")
        if c.multichannel and r.shape[1] < c.reference_count:
            raise InputError(f"reference: {r.shape[1]} channels for {c.reference_count}")
        out = np.zeros((n, n_cmd))
        if c.kernel is controller_kernel:
            _run(c.state, c.params, e, r, f, out)
        else:
            _run_generic(c.kernel, c.state, c.params, e, r, f, out)
        return out[:, 0] if flat else out
