"""Where the shipped data files (the repository's ``datasets/`` folder) are on this machine."""

from __future__ import annotations

from pathlib import Path

from seatbase.errors import InputError

_PACKAGE_DIR = Path(__file__).resolve().parent


def datasets_dir() -> Path:
    """Return the folder of shipped data files.

    A wheel carries ``datasets/`` inside this package as ``_shipped_datasets`` (pyproject.toml);
    a source checkout or an editable install uses the repository's ``datasets/`` folder.

    Returns
    -------
    Path
        The first of those folders that exists.

    Raises
    ------
    InputError
        If neither folder exists (a broken install).
    """
    for candidate in (_PACKAGE_DIR / "_shipped_datasets", _PACKAGE_DIR.parent / "datasets"):
        if candidate.is_dir():
            return candidate
    raise InputError("shipped datasets not found: reinstall activeseat (pip install .)")


def dataset_path(name: str) -> Path:
    """Return the path of one shipped data file, e.g. ``dataset_path("table_3_1_vertical.csv")``.

    Parameters
    ----------
    name : str
        The file's name inside the shipped data folder.

    Returns
    -------
    Path
        Its path under :func:`datasets_dir`.

    Raises
    ------
    InputError
        If no such file is shipped.
    """
    path = datasets_dir() / name
    if not path.is_file():
        raise InputError(f"shipped dataset {name!r} not found in {datasets_dir()}")
    return path
