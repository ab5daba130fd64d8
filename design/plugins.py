"""Controller kinds and plants from installed distributions (entry points).

A distribution declares, in its ``pyproject.toml``::

    [project.entry-points."activeseat.controllers"]
    my-kind = "my_package.my_kind:KIND"        # a ControllerKind
    [project.entry-points."activeseat.plants"]
    my-plant = "my_package.my_plant"           # a module that registers on import

An entry point names a :class:`~design.controllers.ControllerKind` (group
``activeseat.controllers``) or :class:`~design.plants.PlantKind` (``activeseat.plants``),
which is registered; a function, which is called (and what it returns registered when it is
such a record); or a module, whose import registers its records as the built-in modules do.
:func:`load_plugins` loads both groups once per process (the command line calls it at start);
a plug-in that fails to load or register is a one-line InputError naming it.
"""

from __future__ import annotations

import functools
import inspect
from importlib.metadata import entry_points

from seatbase.errors import InputError

CONTROLLER_GROUP = "activeseat.controllers"
PLANT_GROUP = "activeseat.plants"


def _registrars() -> dict[str, tuple[type, object]]:
    """Per group: (the record type, its register function)."""
    from design.controllers import ControllerKind, register_controller
    from design.plants import PlantKind, register_plant

    return {CONTROLLER_GROUP: (ControllerKind, register_controller),
            PLANT_GROUP: (PlantKind, register_plant)}


def _load_one(point, record_type: type, register) -> None:
    loaded = point.load()
    if callable(loaded) and not inspect.isclass(loaded):
        loaded = loaded()
    if isinstance(loaded, record_type):
        register(loaded)


@functools.cache
def load_plugins() -> tuple[str, ...]:
    """Load the entry points of :data:`CONTROLLER_GROUP` and :data:`PLANT_GROUP` (once per
    process); return their ``group:name`` labels. Raises InputError (one line) for a plug-in
    that cannot be imported or registered."""
    loaded = []
    for group, (record_type, register) in _registrars().items():
        for point in entry_points(group=group):
            try:
                _load_one(point, record_type, register)
            except Exception as error:  # a plug-in's own failure, whatever it is
                text = " ".join(str(error).split()) or type(error).__name__
                raise InputError(f"plug-in {point.name!r} ({group} = {point.value}): "
                                 f"{type(error).__name__}: {text}") from error
            loaded.append(f"{group}:{point.name}")
    return tuple(loaded)
