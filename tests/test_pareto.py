"""Pareto fronts of attenuation against electrical power (design/sweep/pareto.py), and the
shipped effort-weight sweep on the validated twin end to end (Dask, about 30 s).

Measured (seed 0, rig-single-6hz-sp1): the raw fronts are monotone (no point dominated); the
Wk-weighted attenuation saturates at 12.3 dB (fxlms 12.25-12.32 dB, lqg 12.31-12.33 dB for rho
<= 0.03: the seat pan's Wk r.m.s. beside the 6 Hz tone, which no 6-Hz controller touches), so
below rho 0.03 more power buys no more of it: fxlms rho 1e-4, 1e-3, 1e-2 and lqg 1e-4, 1e-3
are dominated, by at most 0.071 dB; from rho 0.03 up both weighted fronts are monotone. At half
the power above idle: raw 8.6 of 46.0 dB (fxlms, 19 %), weighted 7.7 of 12.3 dB (63 %); lqg
raw 22 %, weighted 7.5 of 12.3 dB (60 %).
"""

import numpy as np
import pandas as pd
import pytest

from design.sweep.pareto import (
    CONTROL_POWER,
    HEADLINE,
    POWER,
    WEIGHT,
    WEIGHTED,
    dominance_margin,
    dominated_mask,
    front,
    share_at_power,
)
from seatbase.errors import InputError


def test_dominated_points_by_hand():
    power = [1.0, 2.0, 2.0, 3.0, 1.5]
    value = [5.0, 10.0, 8.0, 9.0, 5.0]
    # (2, 8) is beaten by (2, 10); (3, 9) by (2, 10); (1.5, 5) by (1, 5)
    np.testing.assert_array_equal(dominated_mask(power, value),
                                  [False, False, True, True, True])
    assert not dominated_mask([1.0, 1.0], [2.0, 2.0]).any()   # equal points: neither
    # (2, 8) is 2 below (2, 10); (3, 9) 1 below it; (1.5, 5) is beaten by (1, 5) in power only
    np.testing.assert_allclose(dominance_margin(power, value), [0.0, 0.0, 2.0, 1.0, 0.0])


def _points():
    return pd.DataFrame({"controller": ["a"] * 4, WEIGHT: [0.0, 0.1, 1.0, 10.0],
                         POWER: [20.0, 16.0, 12.0, 10.5], CONTROL_POWER: [10.0, 6.0, 2.0, 0.5],
                         "attenuation_db": [40.0, 20.0, 6.0, 1.0]})


def test_share_at_power_interpolates_on_the_front():
    share = share_at_power(_points(), "a", 0.5, power=CONTROL_POWER)
    # 5 W lies between (2 W, 6 dB) and (6 W, 20 dB): 6 + 14 * 3/4 = 16.5 dB
    assert share.value == pytest.approx(16.5) and share.share == pytest.approx(16.5 / 40.0)
    total = share_at_power(_points(), "a", 0.5)   # 10 W: below the least power on the front
    assert total.value is None and "least power is 10.5 W" in total.reason
    assert list(front(_points(), "a")[WEIGHT]) == [10.0, 1.0, 0.1, 0.0]
    with pytest.raises(InputError, match="no case of 'b'"):
        share_at_power(_points(), "b")


def test_effort_weight_sweep_on_the_validated_twin(tmp_path):
    from activeseat.pipeline import run_pareto_stage
    from activeseat.report_sections import _pareto_section

    stage = run_pareto_stage(tmp_path, quick=False)
    assert stage["failed"] == 0 and stage["cases"] == 20
    points = pd.DataFrame(stage["points"])
    # raw attenuation: monotone, no point is dominated by another of the same controller
    assert not points[f"dominated.{HEADLINE}"].any()
    # Wk-weighted attenuation: monotone from rho 0.03 up; below, it saturates (the Wk r.m.s.
    # beside the tone), and what is dominated is dominated by less than 0.1 dB, at the top
    weighted = points[f"dominated.{WEIGHTED}"].astype(bool)
    assert not weighted[points[WEIGHT] >= 0.03].any()
    assert weighted.sum() >= 1
    assert points.loc[weighted, f"dominated_by_db.{WEIGHTED}"].max() < 0.1
    top = points.groupby("controller")[WEIGHTED].transform("max")
    assert (top - points[WEIGHTED])[weighted].max() < 0.1
    for controller in ("fxlms", "lqg"):
        for metric in (HEADLINE, WEIGHTED):
            line = front(points, controller, metric)
            assert np.all(np.diff(line[POWER]) > 0) and np.all(np.diff(line[metric]) > 0)
    # the weighted attenuation is the broadband one: far below the tone's
    assert points[WEIGHTED].max() < 13.0 < 38.0 < points[HEADLINE].max()
    # the effort weight means the same in both: a tone's residual is rho / (1 + rho) of it
    # wherever the table's wander does not limit the attenuation first (rho >= 0.1)
    heavy = points[points[WEIGHT] >= 0.1]
    theory = 20 * np.log10((1 + heavy[WEIGHT]) / heavy[WEIGHT])
    assert np.max(np.abs(heavy["attenuation_db"] - theory)) < 1.0
    shares = {(s["controller"], s["metric"], s["power"]): s for s in stage["shares"]}
    # half the total power is out of reach: the drives' idle power (10 W) is more than half
    total = shares[("fxlms", HEADLINE, POWER)]
    assert total["share"] is None or np.isnan(total["share"])
    assert 0.5 * total["unweighted_power_w"] < 10.0
    # at half the power above idle the narrow-band FXLMS keeps about a fifth of its dB
    control = shares[("fxlms", HEADLINE, CONTROL_POWER)]
    assert 0.15 < control["share"] < 0.25
    assert control["unweighted_value"] > 40.0
    # ... and most of its Wk-weighted attenuation (measured 63 %; lqg 60 %)
    for controller in ("fxlms", "lqg"):
        assert 0.5 < shares[(controller, WEIGHTED, CONTROL_POWER)]["share"] < 0.75
    section = _pareto_section(stage)
    assert any("attenuation (worst tone): no point is dominated" in p
               for p in section.paragraphs)
    assert any(p.startswith("Wk-weighted attenuation: ") and "by at most" in p
               for p in section.paragraphs)
    assert len(section.figures) == 2
