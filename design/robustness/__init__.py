"""Robustness to model error: the controller on a plant whose true secondary path differs from
its model by a gain and a phase (:mod:`.map`), the grids (:mod:`.grid`), the plot (:mod:`.plot`,
imported on demand: it loads matplotlib)."""

from design.robustness.grid import parse_grid
from design.robustness.map import (
    DEFAULT_GAINS,
    DEFAULT_PHASES,
    SETTLE_TIME_CONSTANTS,
    RobustnessMap,
    RobustnessPoint,
    map_document,
    predicted_edge_deg,
    robustness_map,
    write_map_json,
)


def robustness_png(result: RobustnessMap) -> bytes:
    """The map as a PNG (see :mod:`design.robustness.plot`)."""
    from design.robustness.plot import robustness_png as png

    return png(result)


def write_map_png(path, result: RobustnessMap):
    """Write the map's PNG atomically (see :mod:`design.robustness.plot`)."""
    from design.robustness.plot import write_map_png as write

    return write(path, result)


__all__ = ["DEFAULT_GAINS", "DEFAULT_PHASES", "SETTLE_TIME_CONSTANTS", "RobustnessMap",
           "RobustnessPoint", "map_document", "parse_grid", "predicted_edge_deg",
           "robustness_map", "robustness_png", "write_map_json", "write_map_png"]
