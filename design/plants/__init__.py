"""Simulated plants: the shared :class:`Plant` and :class:`Occupant`, the registry, the plants.

Built in: ``thesis-sim`` (:mod:`design.plants.thesis_sim`), ``rig-twin``
(:mod:`design.plants.rig_twin`, kernel in :mod:`design.plants.rig_twin_kernel`, calibration
report in :mod:`design.plants.calibration`), ``rig-twin-pitch`` (the rig twin in heave and
pitch with the two actuators driven separately, multichannel: :mod:`design.plants.bounce_pitch`)
and ``identified`` (a user's seat from its
identified paths, :mod:`design.plants.identified`; :func:`resolve_plant` reads a PLANT.toml).
Open-loop runs: :func:`simulate` (:mod:`design.plants.simulation`).
A new plant is one module that builds a :class:`Plant` and calls :func:`register_plant` (see
CONTRIBUTING.md).
"""

from design.plants import bounce_pitch, identified, rig_twin, thesis_sim  # importing registers them
from design.plants.base import (
    COUNTER_NAMES,
    PLANT_KINDS,
    Occupant,
    Plant,
    PlantKind,
    build_plant,
    register_plant,
)
from design.plants.simulation import simulate, write_simulated_recording
from seatbase.errors import InputError

__all__ = ["COUNTER_NAMES", "PLANT_KINDS", "Occupant", "Plant", "PlantKind", "bounce_pitch",
           "build_plant", "identified", "register_plant", "resolve_plant", "rig_twin", "simulate",
           "thesis_sim", "write_simulated_recording"]


def resolve_plant(name_or_file: str) -> tuple[str, dict]:
    """(plant kind, builder options) for a registered plant name or a PLANT.toml file.

    Parameters
    ----------
    name_or_file : str
        A registered plant name (:data:`PLANT_KINDS`) or the path of a ``.toml`` file.

    Returns
    -------
    kind : str
        The plant kind (``identified`` for a PLANT.toml).
    options : dict
        Builder options: ``{}`` for a name, ``{"file": <absolute path>}`` for a file.

    Raises
    ------
    InputError
        If the name is not registered and is not a ``.toml`` path, or the file does not exist.
    """
    if name_or_file in PLANT_KINDS:
        return name_or_file, {}
    if str(name_or_file).lower().endswith(".toml"):
        from pathlib import Path

        path = Path(name_or_file)
        if not path.is_file():
            raise InputError(f"{path}: not found")
        return "identified", {"file": str(path.resolve())}
    raise InputError(f"unknown plant {name_or_file!r} (known: {', '.join(PLANT_KINDS)}; or a "
                     "PLANT.toml file)")
