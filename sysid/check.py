"""Regression checks of identified parameters: has the seat or the occupant fit drifted?

Two PATH.json (``sysid.paths``) or two FIT.json (``fitting.fit``) files are compared, each
quantity against an allowance of ``tolerance + coverage * u_c`` where u_c is the combined
standard uncertainty sqrt(u_new^2 + u_base^2) of the difference (0 where a file states none):

- PATH.json: each baseline mode is matched to the nearest new mode in frequency; compared are
  its frequency (tolerance relative, ``frequency_percent``), its damping (relative,
  ``damping_percent``), and the path's gain (dB, ``gain_db``) and phase (deg, ``phase_deg``)
  at target frequencies (default: the baseline's modes, else 4, 6, 8 and 12 Hz below
  Nyquist), from the FIR taps. A missing or extra mode is a drift.
- FIT.json: each parameter (relative, ``parameter_percent``; standard errors from the files)
  and each GOF fraction (may not fall by more than ``gof``).

``Comparison.drifted`` is True when any row exceeds its allowance.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy import signal

from seatbase.errors import InputError
from seatbase.files import read_json
from sysid.paths import load_path

DEFAULT_TARGETS_HZ = (4.0, 6.0, 8.0, 12.0)


@dataclass(frozen=True)
class Tolerances:
    """Allowed differences besides the uncertainties; ``coverage`` multiplies u_c."""

    frequency_percent: float = 1.0
    damping_percent: float = 20.0
    gain_db: float = 1.0
    phase_deg: float = 10.0
    parameter_percent: float = 5.0
    gof: float = 0.02
    coverage: float = 3.0


@dataclass(frozen=True)
class Row:
    """One compared quantity: ``baseline``, ``new``, ``difference``, ``allowed`` (same unit)."""

    quantity: str
    unit: str
    baseline: float
    new: float
    difference: float
    allowed: float

    @property
    def drifted(self) -> bool:
        """The difference exceeds the allowance (a NaN difference counts as drift).

        Returns
        -------
        bool
            ``not |difference| <= allowed``.
        """
        return not abs(self.difference) <= self.allowed


@dataclass(frozen=True)
class Comparison:
    """Rows of a check and what was compared (``kind``: "path" or "fit")."""

    kind: str
    rows: tuple[Row, ...]

    @property
    def drifted(self) -> bool:
        """Any row drifted.

        Returns
        -------
        bool
            True when at least one row's difference exceeds its allowance.
        """
        return any(r.drifted for r in self.rows)

    def table(self) -> str:
        """A fixed-width text table, one line per row.

        Returns
        -------
        str
            A header line, then per row the quantity, unit, baseline, new value, difference,
            allowance and ``ok`` or ``DRIFT``.
        """
        lines = [f"{'quantity':<30} {'unit':<6} {'baseline':>12} {'new':>12} {'diff':>11}"
                 f" {'allowed':>10}  status"]
        for r in self.rows:
            lines.append(f"{r.quantity:<30} {r.unit:<6} {r.baseline:>12.6g} {r.new:>12.6g}"
                         f" {r.difference:>11.4g} {r.allowed:>10.4g}  "
                         f"{'DRIFT' if r.drifted else 'ok'}")
        return "\n".join(lines)


def _std(modes: dict, key: str, n: int) -> np.ndarray:
    values = modes.get(key)
    return np.zeros(n) if values is None else np.asarray(values, float)


def _response(model, f_hz):
    _, h = signal.freqz(model.taps, 1, worN=np.asarray(f_hz, float), fs=model.fs_hz)
    return h


def compare_paths(new_path, base_path, tol: Tolerances, targets_hz=None) -> Comparison:
    """Compare two PATH.json files (module docstring).

    Parameters
    ----------
    new_path : str or os.PathLike
        The new PATH.json.
    base_path : str or os.PathLike
        The baseline PATH.json (same input and output).
    tol : Tolerances
        The allowances.
    targets_hz : sequence of float or None, optional
        Frequencies (Hz) at which gain and phase are compared; None: the baseline's modes,
        else those of 4, 6, 8 and 12 Hz below Nyquist.

    Returns
    -------
    Comparison
        Kind ``"path"``: the number of modes, each baseline mode's frequency (Hz) and damping
        against the nearest new mode, then gain (dB) and phase (deg) at each target.

    Raises
    ------
    InputError
        If a file is unreadable, the two paths join different channels, or a target is not
        positive and below the lower Nyquist frequency.
    """
    new, base = load_path(new_path), load_path(base_path)
    if (new.input, new.output) != (base.input, base.output):
        raise InputError(f"{new_path}: path {new.input} -> {new.output} is not the baseline's"
                         f" {base.input} -> {base.output} ({base_path})")
    rows = []
    if base.kind == "modal" and new.kind == "modal":
        bf = np.asarray(base.modes["frequency_hz"], float)
        nf = np.asarray(new.modes["frequency_hz"], float)
        bz, nz = (np.asarray(m.modes["damping"], float) for m in (base, new))
        bfs, nfs = _std(base.modes, "frequency_std_hz", bf.size), _std(new.modes,
                                                                        "frequency_std_hz",
                                                                        nf.size)
        bzs, nzs = _std(base.modes, "damping_std", bf.size), _std(new.modes, "damping_std",
                                                                  nf.size)
        rows.append(Row("number of modes", "", bf.size, nf.size, nf.size - bf.size, 0.0))
        for i, f0 in enumerate(bf):
            j = int(np.argmin(np.abs(nf - f0)))
            uc_f = np.hypot(bfs[i], nfs[j])
            rows.append(Row(f"mode {i + 1} frequency", "Hz", f0, nf[j], nf[j] - f0,
                            tol.frequency_percent / 100 * f0 + tol.coverage * uc_f))
            uc_z = np.hypot(bzs[i], nzs[j])
            rows.append(Row(f"mode {i + 1} damping", "", bz[i], nz[j], nz[j] - bz[i],
                            tol.damping_percent / 100 * bz[i] + tol.coverage * uc_z))
    if targets_hz is None:
        targets_hz = (base.modes["frequency_hz"] if base.kind == "modal"
                      else [f for f in DEFAULT_TARGETS_HZ if f < base.fs_hz / 2])
    targets = np.asarray(targets_hz, float)
    if targets.size == 0 or np.any(targets <= 0) or np.any(targets >= min(new.fs_hz,
                                                                           base.fs_hz) / 2):
        raise InputError(f"--targets-hz must be positive and below Nyquist"
                         f" ({min(new.fs_hz, base.fs_hz) / 2:g} Hz)")
    hb, hn = _response(base, targets), _response(new, targets)
    for f0, b, n in zip(targets, hb, hn, strict=True):
        gb, gn = 20 * np.log10(abs(b)), 20 * np.log10(abs(n))
        rows.append(Row(f"gain at {f0:g} Hz", "dB", gb, gn, gn - gb, tol.gain_db))
        phase = float(np.degrees(np.angle(n / b)))
        rows.append(Row(f"phase at {f0:g} Hz", "deg", float(np.degrees(np.angle(b))),
                        float(np.degrees(np.angle(n))), phase, tol.phase_deg))
    return Comparison("path", tuple(rows))


def compare_fits(new_path, base_path, tol: Tolerances) -> Comparison:
    """Compare two FIT.json files (module docstring).

    Parameters
    ----------
    new_path : str or os.PathLike
        The new FIT.json.
    base_path : str or os.PathLike
        The baseline FIT.json (same model).
    tol : Tolerances
        The allowances.

    Returns
    -------
    Comparison
        Kind ``"fit"``: each baseline parameter (SI units), then each GOF present in both
        (only a fall counts as a difference).

    Raises
    ------
    InputError
        If a file is unreadable or lacks ``model``, ``parameters`` or ``gof``, the models
        differ, or a baseline parameter is missing from the new file.
    """
    new, base = read_json(new_path), read_json(base_path)
    for name, doc in ((new_path, new), (base_path, base)):
        for key in ("model", "parameters", "gof"):
            if not isinstance(doc, dict) or key not in doc:
                raise InputError(f"{name}: key {key!r} is missing")
    if new["model"] != base["model"]:
        raise InputError(f"{new_path}: model {new['model']!r} is not the baseline's"
                         f" {base['model']!r} ({base_path})")
    rows = []
    new_se, base_se = new.get("standard_errors") or {}, base.get("standard_errors") or {}
    for name, b in base["parameters"].items():
        if name not in new["parameters"]:
            raise InputError(f"{new_path}: parameter {name!r} of the baseline is missing")
        n = float(new["parameters"][name])
        uc = np.hypot(float(new_se.get(name, 0.0) or 0.0), float(base_se.get(name, 0.0) or 0.0))
        rows.append(Row(f"parameter {name}", "SI", float(b), n, n - float(b),
                        tol.parameter_percent / 100 * abs(float(b)) + tol.coverage * uc))
    for name, b in base["gof"].items():
        n = new["gof"].get(name)
        if b is None or n is None:
            continue
        # only a fall in goodness of fit is a drift
        rows.append(Row(f"gof {name}", "", float(b), float(n), min(float(n) - float(b), 0.0),
                        tol.gof))
    return Comparison("fit", tuple(rows))


def compare_files(new_path: str | os.PathLike, base_path: str | os.PathLike,
                  tol: Tolerances | None = None, targets_hz=None) -> Comparison:
    """Compare two PATH.json or two FIT.json files, told apart by their keys.

    Parameters
    ----------
    new_path : str or os.PathLike
        The new file.
    base_path : str or os.PathLike
        The baseline file, of the same kind.
    tol : Tolerances or None, optional
        The allowances; None: the defaults of :class:`Tolerances`.
    targets_hz : sequence of float or None, optional
        Gain and phase frequencies (Hz) of a path comparison (see :func:`compare_paths`).

    Returns
    -------
    Comparison
        The rows of :func:`compare_paths` or :func:`compare_fits`.

    Raises
    ------
    InputError
        If a file is neither kind (``taps`` for a path, ``parameters`` for a fit), the two
        kinds differ, or the comparison itself refuses the files.
    """
    tol = tol or Tolerances()
    kinds = []
    for name in (new_path, base_path):
        doc = read_json(name)
        if isinstance(doc, dict) and "taps" in doc:
            kinds.append("path")
        elif isinstance(doc, dict) and "parameters" in doc:
            kinds.append("fit")
        else:
            raise InputError(f"{name}: neither a PATH.json (taps) nor a FIT.json (parameters)")
    if kinds[0] != kinds[1]:
        raise InputError(f"{new_path} is a {kinds[0]} file, the baseline {base_path} a"
                         f" {kinds[1]} file")
    if kinds[0] == "path":
        return compare_paths(new_path, base_path, tol, targets_hz)
    return compare_fits(new_path, base_path, tol)
