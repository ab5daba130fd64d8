"""What a user looks at after a sweep: the summary table and the plots.

The headline metric of a row is ``attenuation_db`` = the worst (smallest) attenuation over the
tones at the row's error sensor (dB), taken from its ``attenuation_db.<error sensor>.<f>``
columns. The summary gives, per controller and per level of each factor (a factor with more
than ``MAX_LEVELS`` distinct values is cut into ``MAX_LEVELS`` equal-width bins), the number of
cases, of failed cases, and the 5/50/95 % quantiles of that attenuation, of ``command_peak``
and of ``saturated_fraction`` over the cases that ran. Plots: the attenuation distribution per
controller, and a map over two factors (median per cell for discrete factors, the cases as
points for continuous ones).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from design.sweep.engine import MANIFEST
from design.sweep.results import results_dir
from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes, read_json

HEADLINE = "attenuation_db"
SUMMARY_METRICS = (HEADLINE, "command_peak", "saturated_fraction")
QUANTILES = (0.05, 0.5, 0.95)
MAX_LEVELS = 8


@dataclass(frozen=True)
class SweepReport:
    """The summary table of a sweep and the plots written for it."""

    table: pd.DataFrame
    plots: tuple[Path, ...]


def load_results(out: str | Path) -> tuple[pd.DataFrame, dict]:
    """The rows of a sweep folder (with the headline ``attenuation_db`` column) and its
    manifest; InputError if the folder is not a sweep or has no row."""
    out = Path(out)
    if not (out / MANIFEST).is_file():
        raise InputError(f"{out}: not a sweep folder (no {MANIFEST})")
    manifest = read_json(out / MANIFEST)
    if not any(results_dir(out).glob("*.parquet")):
        raise InputError(f"{out}: the sweep has no result row yet")
    frame = pd.read_parquet(results_dir(out))
    frame[HEADLINE] = _worst_attenuation(frame)
    return frame, manifest


def _worst_attenuation(frame: pd.DataFrame) -> pd.Series:
    if "error_sensor" not in frame.columns:
        return pd.Series(np.nan, index=frame.index)
    worst = pd.Series(np.nan, index=frame.index)
    for sensor in frame["error_sensor"].dropna().unique():
        columns = [c for c in frame.columns if c.startswith(f"{HEADLINE}.{sensor}.")]
        rows = frame["error_sensor"] == sensor
        worst[rows] = frame.loc[rows, columns].min(axis=1, skipna=True)
    return worst


def _levels(values: pd.Series) -> pd.Series:
    """The factor's levels as they are, or equal-width bins for a many-valued number."""
    if values.nunique() <= MAX_LEVELS or not pd.api.types.is_numeric_dtype(values):
        return values
    return pd.cut(values, MAX_LEVELS).astype(str)


def summary_table(frame: pd.DataFrame, factor_columns) -> pd.DataFrame:
    """Quantiles of the summary metrics per controller and factor level (see the module)."""
    rows = []
    ok = frame["error"] == ""
    groups = [("all", pd.Series("all", index=frame.index))]
    groups += [(f, _levels(frame[f])) for f in factor_columns if frame[f].notna().any()]
    for factor, levels in groups:
        for (controller, level), part in frame.groupby([frame["controller"], levels],
                                                       sort=True, dropna=True):
            good = part[ok[part.index]]
            row = {"controller": controller, "factor": factor,
                   "level": f"{level:g}" if isinstance(level, float) else str(level),
                   "cases": len(part), "failed": len(part) - len(good)}
            for metric in SUMMARY_METRICS:
                values = good[metric].dropna() if metric in good else pd.Series(dtype=float)
                for q in QUANTILES:
                    row[f"{metric}.q{round(100 * q):02d}"] = (float(values.quantile(q))
                                                            if len(values) else np.nan)
            rows.append(row)
    return pd.DataFrame(rows)


def format_summary(table: pd.DataFrame) -> str:
    """The summary as a terminal table (quantiles as ``q05/q50/q95``)."""
    shown = table[["controller", "factor", "level", "cases", "failed"]].copy()
    for metric, fmt in zip(SUMMARY_METRICS, ("{:.1f}", "{:.0f}", "{:.3f}"), strict=True):
        shown[metric] = [
            "/".join("-" if np.isnan(v) else fmt.format(v) for v in values)
            for values in table[[f"{metric}.q{round(100 * q):02d}" for q in QUANTILES]].to_numpy()]
    return shown.to_string(index=False)


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def distribution_plot(frame: pd.DataFrame, path: str | Path) -> Path:
    """Box plot with every case as a point: the headline attenuation per controller."""
    plt = _pyplot()
    ok = frame[(frame["error"] == "") & frame[HEADLINE].notna()]
    controllers = sorted(frame["controller"].unique())
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    data = [ok.loc[ok["controller"] == c, HEADLINE].to_numpy() for c in controllers]
    ax.boxplot([d if d.size else [np.nan] for d in data], showfliers=False)
    ax.set_xticks(range(1, len(controllers) + 1), controllers)
    rng = np.random.default_rng(0)
    for i, d in enumerate(data, start=1):
        ax.plot(i + 0.12 * rng.uniform(-1, 1, d.size), d, ".", alpha=0.5, ms=4)
    failed = {c: int(((frame["controller"] == c) & (frame["error"] != "")).sum())
              for c in controllers}
    ax.set_xlabel("controller (failed cases: " + ", ".join(f"{c} {n}" for c, n in failed.items())
                  + ")")
    ax.set_ylabel("attenuation at the error sensor,\nworst tone (dB)")
    fig.tight_layout()
    return _save(fig, Path(path))


def map_plot(frame: pd.DataFrame, x: str, y: str, path: str | Path,
             metric: str = HEADLINE) -> Path:
    """One panel per controller of ``metric`` over factors ``x`` and ``y``."""
    plt = _pyplot()
    for name in (x, y):
        if name not in frame.columns:
            raise InputError(f"--x/--y: no factor {name!r} in the sweep")
    if metric not in frame.columns:
        raise InputError(f"--metric: no column {metric!r} in the results")
    ok = frame[(frame["error"] == "") & frame[metric].notna() & frame[x].notna()
               & frame[y].notna()]
    controllers = sorted(frame["controller"].unique())
    fig, axes = plt.subplots(1, len(controllers), figsize=(4.2 * len(controllers), 3.6),
                             squeeze=False)
    grid = ok[x].nunique() <= 2 * MAX_LEVELS and ok[y].nunique() <= 2 * MAX_LEVELS
    vmin, vmax = (ok[metric].min(), ok[metric].max()) if len(ok) else (0.0, 1.0)
    for ax, controller in zip(axes[0], controllers, strict=True):
        part = ok[ok["controller"] == controller]
        ax.set_title(controller)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        if part.empty:
            ax.text(0.5, 0.5, "no case ran", ha="center", transform=ax.transAxes)
            continue
        if grid:  # every cell of the sweep, blank where no case of it ran
            cells = frame[(frame["controller"] == controller) & frame[x].notna()
                          & frame[y].notna()].assign(**{metric: lambda f: f[metric].where(
                              f["error"] == "")})
            table = cells.pivot_table(index=y, columns=x, values=metric, aggfunc="median",
                                      dropna=False)
            image = ax.imshow(table.to_numpy(), origin="lower", aspect="auto", vmin=vmin,
                              vmax=vmax, cmap="viridis")
            ax.set_xticks(range(table.shape[1]), [f"{v:g}" if isinstance(v, float) else v
                                                   for v in table.columns], rotation=45)
            ax.set_yticks(range(table.shape[0]), [f"{v:g}" if isinstance(v, float) else v
                                                   for v in table.index])
            for (i, j), v in np.ndenumerate(table.to_numpy()):
                if np.isfinite(v):
                    ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7, color="w")
        else:
            image = ax.scatter(part[x], part[y], c=part[metric], vmin=vmin, vmax=vmax, s=12,
                               cmap="viridis")
        fig.colorbar(image, ax=ax, label=metric)
    fig.tight_layout()
    return _save(fig, Path(path))


def sweep_report(out: str | Path, folder: str | Path) -> SweepReport:
    """The summary table of the sweep in ``out``; writes ``attenuation_distribution.png`` and,
    for a sweep of two or more factors, the map over its first two into ``folder``."""
    frame, manifest = load_results(out)
    factors = list(manifest["factor_columns"])
    folder = Path(folder)
    plots = [distribution_plot(frame, folder / "attenuation_distribution.png")]
    if len(factors) >= 2:
        x, y = factors[:2]
        plots.append(map_plot(frame, x, y, folder / f"map_{x}_{y}.png"))
    return SweepReport(summary_table(frame, factors), tuple(plots))
