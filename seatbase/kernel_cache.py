"""The on-disk cache of the compiled numba kernels, keyed by the kernels' sources.

numba re-validates a cached function by the timestamp of its own source file only, not of the
functions it calls: a loop that inlines an edited kernel would be served stale from its cache.
:func:`cached_kernel` is ``numba.njit(cache=True, ...)`` with the cache in a folder named by a
hash of every Python source of :data:`KEYED_PACKAGES` (and the numba and Python versions): an
edited kernel, or a new release, gets a new folder and is compiled afresh, and nothing ever has
to be deleted by hand. The folder is ``$ACTIVESEAT_CACHE_DIR/numba/<key>``, else
``$XDG_CACHE_HOME/activeseat/numba/<key>`` or ``~/.cache/activeseat/numba/<key>``
(``$NUMBA_CACHE_DIR``, when set, is used as the root instead). Old keys' folders are left for
the user to remove; each holds only compiled code.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

import numba
from numba.core import config

CACHE_ENV = "ACTIVESEAT_CACHE_DIR"
KEYED_PACKAGES = ("seatbase", "sysid", "design")


@functools.cache
def source_key() -> str:
    """Hash of the sources of :data:`KEYED_PACKAGES` and the numba and Python versions.

    Computed once per process.

    Returns
    -------
    str
        The first 16 hexadecimal digits of the SHA-256 of the versions and of every ``*.py``
        file (path and bytes) of the keyed packages.
    """
    digest = hashlib.sha256(f"{numba.__version__}\n{sys.version}\n".encode())
    root = Path(__file__).resolve().parent.parent
    for package in KEYED_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_folder() -> Path:
    """The folder numba caches this package's kernels in (see the module docstring).

    Returns
    -------
    Path
        ``<root>/<source_key()>``, the root being ``$NUMBA_CACHE_DIR/activeseat``, else
        ``$ACTIVESEAT_CACHE_DIR/numba``, else ``$XDG_CACHE_HOME/activeseat/numba`` or
        ``~/.cache/activeseat/numba``.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        root = Path(os.environ["NUMBA_CACHE_DIR"]) / "activeseat"
    elif os.environ.get(CACHE_ENV):
        root = Path(os.environ[CACHE_ENV]) / "numba"
    else:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        root = Path(base) / "activeseat" / "numba"
    return root / source_key()


def cached_kernel(**options):
    """Decorator: ``numba.njit(cache=True, **options)`` with the cache in :func:`cache_folder`.

    numba fixes a function's cache location when it is decorated, so the folder is set for
    the decoration only and numba's global setting is left as it was.

    Parameters
    ----------
    **options : dict
        Further keyword options of ``numba.njit`` (e.g. ``fastmath``, ``inline``).

    Returns
    -------
    callable
        A decorator that compiles a function with those options and the keyed cache.
    """
    def decorate(function):
        previous = config.CACHE_DIR
        config.CACHE_DIR = str(cache_folder())
        try:
            return numba.njit(cache=True, **options)(function)
        finally:
            config.CACHE_DIR = previous

    return decorate
