"""The model comparison of section 3.6 (Table 3.5): every library model with its published
parameters, our GOF beside the thesis's, and a freshly fitted joint model.

Why the fore-and-aft rows do not reproduce (they are not tuned to): eq. 3.16/3.17 print the
backrest force as (kb + jw cb)(X1 - X0), which puts every DPMI/APM phase 180 degrees off the
data; the library model uses the physical force (X0 - X1). Table 3.4 prints cb = 6210 N s/m,
outside its own Table 3.3 upper bound of 3000 (621 fits far better, a misplaced digit is
likely): the comparison shows both. Even so the GOF differs from Table 3.5 (e.g. DPMI phase),
so the published fore-and-aft row stays unreproduced. The Stein and Qiu-Griffin models are
reconstructed from a garbled Table 3.6 (see their TOML files and ``datasets/README.md``); the
vertical comparison models reproduce Table 3.5 to the printed digit, these two do not.
"""

from __future__ import annotations

from fitting.data import ResponseData, read_response_csv
from fitting.fit import FitResult, fit_model
from fitting.gof import gof_table, mean_gof, reference_gof, table_3_5_models
from fitting.models import load_model, thesis_parameters
from seatbase.errors import InputError
from seatbase.shipped import dataset_path

TARGETS = {"vertical": "table_3_1_vertical.csv", "fore-and-aft": "table_3_2_fore_and_aft.csv"}
THESIS_MODEL = {"vertical": "gan2015-vertical", "fore-and-aft": "gan2015-fore-and-aft"}


def target_data(direction: str) -> ResponseData:
    """Table 3.1 (vertical) or Table 3.2 (fore-and-aft) as :class:`ResponseData`.

    Parameters
    ----------
    direction : str
        ``"vertical"`` or ``"fore-and-aft"``.

    Returns
    -------
    ResponseData
        The shipped target curves of that direction.

    Raises
    ------
    InputError
        If ``direction`` is neither (the message names ``--direction``).
    """
    if direction not in TARGETS:
        raise InputError(f"--direction must be 'vertical' or 'fore-and-aft', not {direction!r}")
    return read_response_csv(dataset_path(TARGETS[direction]))


def compare_models(
    direction: str, starts: int = 8, seed: int = 0, fitted: FitResult | None = None
) -> dict:
    """Table 3.5 rows for ``direction``: ``rows`` of {model, label, ours, thesis, ...}.

    Every comparison model of the direction with its published parameters (the fore-and-aft
    thesis model also with the cb = 621 N s/m erratum), then a joint fit of the thesis's model.

    Parameters
    ----------
    direction : str
        ``"vertical"`` or ``"fore-and-aft"``.
    starts : int, optional
        Number of multistart starting points of the joint fit (used only if ``fitted`` is None).
    seed : int, optional
        Seed of the multistart starting points (used only if ``fitted`` is None).
    fitted : FitResult or None, optional
        A joint fit of the thesis's model; computed with ``starts`` and ``seed`` if not given.

    Returns
    -------
    dict
        ``direction``, ``data`` (the target CSV's name) and ``rows``: per row ``model``,
        ``label``, ``ours`` (GOF per key, fractions), ``ours_mean``, ``thesis`` (the printed GOF
        or None) and, for the fitted row, ``parameters``.

    Raises
    ------
    InputError
        If ``direction`` is unknown.
    """
    data = target_data(direction)
    rows = []
    for name in table_3_5_models(direction):
        spec = load_model(name)
        parameters = thesis_parameters(name)
        ours = gof_table(spec, parameters, data)
        rows.append(
            {
                "model": name,
                "label": f"{name} (published parameters)",
                "ours": ours,
                "ours_mean": mean_gof(ours),
                "thesis": reference_gof(name),
            }
        )
        if name == "gan2015-fore-and-aft":
            corrected = dict(parameters, cb=621.0)
            ours = gof_table(spec, corrected, data)
            rows.append(
                {
                    "model": name,
                    "label": f"{name} (cb = 621 N s/m, erratum)",
                    "ours": ours,
                    "ours_mean": mean_gof(ours),
                    "thesis": None,
                }
            )
    if fitted is None:
        spec = load_model(THESIS_MODEL[direction])
        fitted = fit_model(spec, data, mode="joint", objective="mean", starts=starts, seed=seed)
    rows.append(
        {
            "model": fitted.model,
            "label": f"{fitted.model} (fitted here: {fitted.mode}, {fitted.objective})",
            "ours": fitted.gof,
            "ours_mean": fitted.mean_gof,
            "thesis": None,
            "parameters": fitted.parameters,
        }
    )
    return {"direction": direction, "data": TARGETS[direction], "rows": rows}


def format_table(comparison: dict) -> str:
    """Plain-text Table 3.5: per model, our GOF (%) and the thesis's in brackets.

    Parameters
    ----------
    comparison : dict
        The result of :func:`compare_models`.

    Returns
    -------
    str
        One header and one line per row; ``~`` in brackets marks a published value below zero.
    """
    from fitting.data import GOF_KEYS

    def cell(ours, thesis, published: bool) -> str:
        text = f"{100 * ours:7.1f}" if ours is not None else "      -"
        if thesis is not None:
            return text + f" ({100 * thesis:5.1f})"
        return text + (" (    ~)" if published else "        ")

    header = f"{'model':58s}" + "".join(f"{k:>16s}" for k in GOF_KEYS) + f"{'mean':>9s}"
    lines = [f"GOF % on {comparison['data']}: ours (Table 3.5 in brackets, '~' if < 0)", header]
    for row in comparison["rows"]:
        thesis = row["thesis"] or {}
        published = row["thesis"] is not None
        cells = "".join(
            f"{cell(row['ours'][k], thesis.get(k), published):>16s}" for k in GOF_KEYS
        )
        lines.append(f"{row['label']:58s}{cells}{100 * row['ours_mean']:9.1f}")
    return "\n".join(lines)
