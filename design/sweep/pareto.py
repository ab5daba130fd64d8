"""Pareto fronts of a sweep: attenuation against electrical power, per controller.

A sweep over the effort weight (``datasets/sweeps/effort-pareto.toml``) gives, per controller,
one point (mean electrical power, attenuation) per weight. A point is dominated when another
point of the same controller draws no more power and attenuates no less, one of them strictly;
the front is the non-dominated points by increasing power. The effort weight trades one for
the other monotonically when no point is dominated (:func:`dominated_points`).
:func:`share_at_power` reads the front at a fraction of the unweighted design's power (the
smallest weight of the sweep), linearly in power between front points.

The metrics are :data:`PARETO_METRICS` (columns of the sweep's rows, larger is better): the
raw attenuation at the error sensor (the summary's worst tone) and the comfort-weighted one
(:data:`WEIGHTED`, the Wk-weighted r.m.s. reduction over the whole band); every function
takes the metric by name.
Power is :data:`POWER` (W, the drives' electrical power over the steady windows) or
:data:`CONTROL_POWER`, that power less the drives' idle power (what the control costs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from design.sweep.summary import HEADLINE, _pyplot, _save
from seatbase.errors import InputError

POWER = "electrical_power_mean_w"
IDLE = "electrical_power_idle_w"
CONTROL_POWER = "control_power_w"
WEIGHT = "effort_weight"
#: The comfort-weighted attenuation at the error sensor (dB): the record's ``comfort.gain_db``,
#: 20 log10 of the weighted r.m.s. before over after (the sensor's ISO 2631-1 weighting, Wk at
#: the seat pan; :func:`sysid.iso2631.sensor_weighting`), every sweep row's column.
WEIGHTED = "comfort.gain_db"
#: Attenuation metrics a front is drawn for (dB, larger is better): raw and weighted.
PARETO_METRICS = (HEADLINE, WEIGHTED)


def pareto_points(frame: pd.DataFrame, metrics=PARETO_METRICS) -> pd.DataFrame:
    """The cases that ran with a power and every metric of ``metrics``: controller, effort
    weight, power, control power and the metrics; sorted by controller and weight."""
    metrics = tuple(metrics)
    for column in (*metrics, POWER, IDLE, WEIGHT, "controller", "error"):
        if column not in frame.columns:
            raise InputError(f"pareto: the sweep's rows have no column {column!r} (an "
                             "effort-weight sweep on a plant with a drive power model?)")
    ok = frame[(frame["error"] == "") & frame[POWER].notna()
               & frame[list(metrics)].notna().all(axis=1)]
    if ok.empty:
        raise InputError("pareto: no case of the sweep ran with a power and the metrics")
    out = pd.DataFrame({"controller": ok["controller"], WEIGHT: ok[WEIGHT].astype(float),
                        POWER: ok[POWER].astype(float),
                        CONTROL_POWER: (ok[POWER] - ok[IDLE]).astype(float)})
    for metric in metrics:
        out[metric] = ok[metric].astype(float)
    return out.sort_values(["controller", WEIGHT]).reset_index(drop=True)


def dominated_mask(power_w, value) -> np.ndarray:
    """True where a point is dominated: another has power <= and value >=, one strictly."""
    p = np.asarray(power_w, dtype=float)
    v = np.asarray(value, dtype=float)
    no_worse = (p[None, :] <= p[:, None]) & (v[None, :] >= v[:, None])
    better = (p[None, :] < p[:, None]) | (v[None, :] > v[:, None])
    return np.any(no_worse & better, axis=1)


def dominance_margin(power_w, value) -> np.ndarray:
    """By how much (the metric's unit) each point is beaten: the largest value - this value
    over the points with no more power and no less value (0 for a point not dominated, and for
    one beaten only in power)."""
    p = np.asarray(power_w, dtype=float)
    v = np.asarray(value, dtype=float)
    beaten = dominated_mask(p, v)
    no_worse = (p[None, :] <= p[:, None]) & (v[None, :] >= v[:, None])
    gap = np.where(no_worse, v[None, :] - v[:, None], 0.0).max(axis=1)
    return np.where(beaten, gap, 0.0)


def metric_label(metric: str) -> str:
    """How the report names a metric of :data:`PARETO_METRICS`."""
    return {HEADLINE: "attenuation (worst tone)",
            WEIGHTED: "Wk-weighted attenuation"}.get(metric, metric)


def dominated_points(points: pd.DataFrame, metric: str = HEADLINE) -> pd.DataFrame:
    """``points`` with a ``dominated`` column (per controller, :func:`dominated_mask`)."""
    out = points.copy()
    out["dominated"] = False
    for _, part in out.groupby("controller"):
        out.loc[part.index, "dominated"] = dominated_mask(part[POWER], part[metric])
    return out


def front(points: pd.DataFrame, controller: str, metric: str = HEADLINE) -> pd.DataFrame:
    """The non-dominated points of ``controller`` by increasing power."""
    part = dominated_points(points[points["controller"] == controller], metric)
    return part[~part["dominated"]].sort_values(POWER).reset_index(drop=True)


@dataclass(frozen=True)
class PowerShare:
    """The front read at a fraction of the unweighted design's power.

    Attributes
    ----------
    controller, metric, fraction : what was read.
    power : the power column read (:data:`POWER` or :data:`CONTROL_POWER`).
    unweighted_weight : the effort weight of the unweighted design (the sweep's smallest).
    unweighted_power_w, unweighted_value : its power (W) and metric (dB).
    target_power_w : fraction x its power (W).
    value : the front's metric at that power (dB), None when the front does not reach down
        to it (``reason`` says why).
    share : value / unweighted_value, None with value.
    """

    controller: str
    metric: str
    fraction: float
    power: str
    unweighted_weight: float
    unweighted_power_w: float
    unweighted_value: float
    target_power_w: float
    value: float | None
    share: float | None
    reason: str = ""


def share_at_power(points: pd.DataFrame, controller: str, fraction: float = 0.5,
                   metric: str = HEADLINE, power: str = POWER) -> PowerShare:
    """The share of the unweighted design's ``metric`` the front keeps at ``fraction`` of its
    ``power`` (linear interpolation in power between the front's points)."""
    part = points[points["controller"] == controller]
    if part.empty:
        raise InputError(f"pareto: no case of {controller!r} ran")
    if not 0.0 < fraction <= 1.0:
        raise InputError(f"pareto: fraction must be in (0, 1], got {fraction!r}")
    ref = part.loc[part[WEIGHT].idxmin()]
    target = fraction * float(ref[power])
    line = front(points, controller, metric).sort_values(power)
    p = line[power].to_numpy()
    v = line[metric].to_numpy()
    common = dict(controller=controller, metric=metric, fraction=fraction, power=power,
                  unweighted_weight=float(ref[WEIGHT]), unweighted_power_w=float(ref[power]),
                  unweighted_value=float(ref[metric]), target_power_w=target)
    if target < p[0]:
        return PowerShare(**common, value=None, share=None,
                          reason=f"the front's least power is {p[0]:.3g} W (weight "
                                 f"{line[WEIGHT].iloc[0]:g}), above {target:.3g} W")
    value = float(np.interp(target, p, v))
    return PowerShare(**common, value=value, share=value / float(ref[metric]))


def pareto_plot(points: pd.DataFrame, path: str | Path, metrics=PARETO_METRICS,
                power: str = POWER) -> Path:
    """One panel per metric: every case (weight labelled) and each controller's front."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(metrics), figsize=(6.0 * len(metrics), 4.2), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        for controller, part in points.groupby("controller"):
            marked = dominated_points(part, metric)
            line = front(part, controller, metric)
            (drawn,) = ax.plot(line[power], line[metric], "-o", ms=4, label=f"{controller} front")
            hidden = marked[marked["dominated"]]
            if len(hidden):
                ax.plot(hidden[power], hidden[metric], "x", color=drawn.get_color(),
                        label=f"{controller} dominated")
            for _, row in part.iterrows():
                ax.annotate(f"{row[WEIGHT]:g}", (row[power], row[metric]), fontsize=6,
                            xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("mean electrical power (W)" if power == POWER
                      else "electrical power above idle (W)")
        ax.set_ylabel(f"{metric_label(metric)} (dB)")
        ax.set_title("attenuation against power (labels: effort weight)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, Path(path))


@dataclass(frozen=True)
class ParetoReport:
    """The points of an effort-weight sweep (with ``dominated``), the power shares of each
    controller (at the fraction of the unweighted design's total and control power) and the
    plots written."""

    points: pd.DataFrame
    shares: tuple[PowerShare, ...]
    plots: tuple[Path, ...]

    def share_table(self) -> pd.DataFrame:
        """The shares as a table (one row per controller, metric and power column)."""
        return pd.DataFrame([s.__dict__ for s in self.shares])


def pareto_report(out: str | Path, folder: str | Path, fraction: float = 0.5,
                  metrics=PARETO_METRICS) -> ParetoReport:
    """Read the sweep in ``out``; mark dominated points (``dominated.<metric>``, and by how
    many dB, ``dominated_by_db.<metric>``), read each front at ``fraction`` of
    the unweighted design's power (total and above idle) and write ``pareto.png`` and
    ``pareto_control_power.png`` into ``folder``."""
    from design.sweep.summary import load_results

    frame, _ = load_results(out)
    points = pareto_points(frame, metrics)
    for metric in metrics:
        points[f"dominated.{metric}"] = dominated_points(points, metric)["dominated"]
        points[f"dominated_by_db.{metric}"] = 0.0
        for _, part in points.groupby("controller"):
            points.loc[part.index, f"dominated_by_db.{metric}"] = dominance_margin(
                part[POWER], part[metric])
    shares = tuple(share_at_power(points, c, fraction, m, p)
                   for c in sorted(points["controller"].unique())
                   for m in metrics for p in (POWER, CONTROL_POWER))
    folder = Path(folder)
    plots = (pareto_plot(points, folder / "pareto.png", metrics),
             pareto_plot(points, folder / "pareto_control_power.png", metrics, CONTROL_POWER))
    return ParetoReport(points, shares, plots)
