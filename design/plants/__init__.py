"""Simulated plants: the shared :class:`Plant` and :class:`Occupant`, the registry, the plants.

Built in: ``thesis-sim`` (:mod:`design.plants.thesis_sim`) and ``rig-twin``
(:mod:`design.plants.rig_twin`, kernel in :mod:`design.plants.rig_twin_kernel`, calibration
report in :mod:`design.plants.calibration`). A new plant is one module that builds a
:class:`Plant` and calls :func:`register_plant` (see CONTRIBUTING.md).
"""

from design.plants import rig_twin, thesis_sim  # importing them registers the built-ins
from design.plants.base import (
    COUNTER_NAMES,
    PLANT_KINDS,
    Occupant,
    Plant,
    PlantKind,
    build_plant,
    register_plant,
)

__all__ = ["COUNTER_NAMES", "PLANT_KINDS", "Occupant", "Plant", "PlantKind", "build_plant",
           "register_plant", "rig_twin", "thesis_sim"]
