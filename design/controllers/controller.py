"""The controller object: named coefficients (the CONTROLLER.json document) and its flat arrays.

``Controller(document)`` builds ``params`` and the initial ``state`` from the document's
coefficients with the builder of its registered kind (which validates them), and exposes
``name``, ``fs_hz``, ``state``, ``params``, ``kernel``, ``options`` (the design options read
back from the document's ``design.options``), ``step``, ``reset``, ``watchdog_events`` and
``config``.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from design.controllers.common import (
    P_NCMD,
    P_NERR,
    P_NREF,
    S_EVENTS,
    check_limits,
    finite_number,
)
from design.controllers.controller_dispatch import BUILTIN_CODES, controller_kernel
from design.controllers.registry import controller_kind, make_options
from seatbase.errors import InputError

_NAN = math.nan


def plain(value):
    """Return ``value`` with numpy arrays and scalars turned into lists and Python numbers."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    return value


class Controller:
    """One controller: flat arrays for the kernel plus the JSON-able description."""

    def __init__(self, document: dict, where: str = "controller"):
        document = plain(document)
        kind = controller_kind(document.get("controller"), f"{where}.controller")
        fs = finite_number(document.get("fs_hz"), f"{where}.fs_hz", positive=True)
        limits = check_limits(document.get("limits") or {}, f"{where}.limits")
        coefficients = document.get("coefficients")
        if not isinstance(coefficients, dict):
            raise InputError(f"{where}.coefficients: is missing")
        params, state, weights = kind.build(coefficients, fs, limits, f"{where}.coefficients")
        stored = (document.get("design") or {}).get("options")
        self.options = (make_options(kind, stored, f"{where}.design.options")
                        if isinstance(stored, dict) else None)
        self.kind = kind
        self.kernel = controller_kernel if kind.code in BUILTIN_CODES else kind.kernel
        self.name = kind.name
        self.fs_hz = fs
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.initial_state = np.ascontiguousarray(state, dtype=np.float64)
        self.initial_state.setflags(write=False)
        self.state = self.initial_state.copy()
        self.weights_range = (int(weights[0]), int(weights[1]))
        self._document = document
        # buffers of the (1, 1) step, so that a sample allocates nothing
        self._error_1, self._reference_1, self._command_1 = np.zeros(1), np.zeros(1), np.zeros(1)
        self._no_reference = np.zeros(0)
        if kind.channels == "multi":
            self.channel_names = _channel_names(document, self.channel_counts, where)

    @property
    def multichannel(self) -> bool:
        """True for a kind whose channel counts are in its params (``channels == "multi"``)."""
        return self.kind.channels == "multi"

    @property
    def config(self) -> dict:
        """The JSON-able description (the CONTROLLER.json document)."""
        return copy.deepcopy(self._document)

    @property
    def channel_counts(self) -> tuple[int, int]:
        """(errors in, commands out): (1, 1) for a single-channel kind."""
        if self.kind.channels == "multi":
            return int(self.params[P_NERR]), int(self.params[P_NCMD])
        return 1, 1

    @property
    def reference_count(self) -> int:
        """Reference channels a multichannel kind reads (0 if none; single-channel: 1 or 0)."""
        if self.kind.channels == "multi":
            return int(self.params[P_NREF]) if self.kind.uses_reference else 0
        return int(self.kind.uses_reference)

    @property
    def watchdog_events(self) -> int:
        """Watchdog events since the last reset."""
        return int(self.state[S_EVENTS])

    @property
    def weights(self) -> np.ndarray:
        """A copy of the adaptive weights (LQG: state estimate; FF+PI: filter states)."""
        lo, hi = self.weights_range
        return self.state[lo:hi].copy()

    def step(self, error: float, reference: float | None = None,
             frequency_hz: float | None = None) -> float:
        """Run one sample of a (1, 1) controller; return the command (in the unit of the S
        identification input). ``reference``: the first reference channel (None: none)."""
        if self.channel_counts != (1, 1):
            raise InputError(f"controller {self.name}: has {self.channel_counts[0]} errors and "
                             f"{self.channel_counts[1]} commands (use step_multichannel)")
        r = self._no_reference
        if reference is not None:
            r = self._reference_1
            r[0] = reference
        self._error_1[0] = error
        self.kernel(self.state, self.params, self._error_1, r,
                    _NAN if frequency_hz is None else float(frequency_hz), self._command_1)
        return float(self._command_1[0])

    def step_multichannel(self, errors, reference=None, frequency_hz: float | None = None
                          ) -> np.ndarray:
        """Run one sample: (n_err,) errors -> (n_cmd,) commands (a single-channel kind: (1,))."""
        n_err, n_cmd = self.channel_counts
        e = np.ascontiguousarray(errors, dtype=np.float64).ravel()
        if e.size != n_err:
            raise InputError(f"errors: {e.size} values for {n_err} error channels")
        r = (np.zeros(0) if reference is None
             else np.ascontiguousarray(reference, dtype=np.float64).ravel())
        if self.multichannel and r.size < self.reference_count:
            raise InputError(f"reference: {r.size} values for {self.reference_count} "
                             "reference channels")
        f = _NAN if frequency_hz is None else float(frequency_hz)
        out = np.zeros(n_cmd)
        self.kernel(self.state, self.params, e, r, f, out)
        return out

    def reset(self) -> None:
        """Return to the initial state (zero weights, initial S_hat, seed, counters)."""
        self.state[:] = self.initial_state


def _channel_names(document: dict, counts: tuple[int, int], where: str) -> dict:
    """The ``channels`` block's error and command names; InputError if the counts disagree
    with the coefficients' (n_err, n_cmd)."""
    block = document.get("channels")
    if not isinstance(block, dict):
        raise InputError(f"{where}.channels: is missing (a multichannel controller names its "
                         "errors and commands)")
    out = {}
    for key, count in zip(("errors", "commands"), counts, strict=True):
        names = block.get(key)
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InputError(f"{where}.channels.{key}: must be a list of names")
        if len(names) != count:
            raise InputError(f"{where}.channels.{key}: names {len(names)} channels, the "
                             f"coefficients have {count}")
        out[key] = tuple(names)
    return out
