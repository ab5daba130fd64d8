"""Units: the physical constants every layer shares, and the channel units the tools can interpret.

Lab files spell units many ways (``m/s^2``, ``m/s²``, ``m/s2``, ``m s^-2``). A channel's unit
is mapped to one canonical spelling here; a unit that is not in the table is an error, not a
guess. The data are not rescaled: a path identified from ``N`` to ``g`` has its gains in g/N,
and PATH.json says so.
"""

from __future__ import annotations

from seatbase.errors import InputError

GRAVITY_M_S2 = 9.80665  # standard acceleration of gravity (ISO 80000-3), m/s^2

_SPELLINGS = {
    "": ("", "none"),
    "1": ("1", "-", "dimensionless"),
    "s": ("s", "sec", "second", "seconds"),
    "Hz": ("hz", "1/s"),
    "m": ("m", "meter", "metre"),
    "mm": ("mm",),
    "m/s": ("m/s", "m s^-1", "m*s^-1"),
    "mm/s": ("mm/s",),
    "m/s^2": ("m/s^2", "m/s²", "m/s2", "m s^-2", "m*s^-2", "m/s/s", "m/sec^2", "(m/s)/s"),
    "mm/s^2": ("mm/s^2", "mm/s²", "mm/s2"),
    "g": ("g", "g0", "gn"),
    "N": ("n", "newton", "newtons"),
    "kN": ("kn",),
    "lbf": ("lbf",),
    "V": ("v", "volt", "volts"),
    "mV": ("mv",),
    "Pa": ("pa",),
    "rad": ("rad",),
    "rad/s^2": ("rad/s^2", "rad/s²", "rad/s2", "rad s^-2"),   # angular (pitch) acceleration
    "deg": ("deg", "°", "degree", "degrees"),
    "mm/N": ("mm/n",),
    "m/N": ("m/n",),
    "(m/s)/N": ("(m/s)/n", "m/s/n", "m/(n s)", "m/(n*s)"),
    "(m/s^2)/N": ("(m/s^2)/n", "m/s^2/n", "(m/s²)/n", "m/(n s^2)", "m/(n*s^2)", "1/kg",
                  "m/s2/n", "(m/s2)/n"),
    "g/N": ("g/n",),
    "kg": ("kg",),
}
_LOOKUP = {spelling: canonical for canonical, spellings in _SPELLINGS.items()
           for spelling in (*spellings, canonical.lower())}


def canonical_unit(unit: str, where: str) -> str:
    """The canonical spelling of ``unit``; InputError naming ``where`` if it is unknown.

    Parameters
    ----------
    unit : str
        The unit as written in a file (case and blanks are ignored).
    where : str
        File and field for the error message, e.g. ``"rec.tdms: channel 'acc1'"``.

    Returns
    -------
    str
        The canonical spelling (e.g. ``"m/s^2"`` for ``"m/s²"``); ``""`` for no unit.

    Raises
    ------
    InputError
        If ``unit`` is not in the table of units the tools can interpret.
    """
    key = " ".join(str(unit).split()).lower()
    if key not in _LOOKUP:
        known = ", ".join(sorted(c for c in _SPELLINGS if c))
        raise InputError(f"{where}: unit {unit!r} is not one the tools can interpret ({known})")
    return _LOOKUP[key]


def ratio_unit(output_unit: str, input_unit: str) -> str:
    """Unit of a path's gain, output per input (``""`` when either is unknown).

    Parameters
    ----------
    output_unit : str
        Canonical unit of the path's output.
    input_unit : str
        Canonical unit of the path's input.

    Returns
    -------
    str
        ``"<output>/<input>"`` (the output in parentheses when it holds a ``/``), the output unit
        alone when the input is dimensionless (``"1"``), ``""`` when either is empty.
    """
    if not output_unit or not input_unit:
        return ""
    if input_unit == "1":
        return output_unit
    num = f"({output_unit})" if "/" in output_unit else output_unit
    return f"{num}/{input_unit}"
