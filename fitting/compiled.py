"""Compiled, cached CasADi functions: generated C built once per machine, like numba's cache.

:func:`compiled` turns a CasADi ``Function`` into one loaded from a shared library made by
``gcc -O2 -shared -fPIC`` from the C that CasADi generates for it (``CodeGenerator``). The
library is cached under :func:`cache_dir` with a name keyed by a hash of the serialised
function (which determines the generated source), the CasADi version and the compiler command,
so it is compiled once and reused by every later process; it is written under a temporary
name and moved into place with ``os.replace``, so concurrent processes never load a partial
file. When the compiler is missing, compilation or loading fails, the original function
(CasADi's virtual machine) is returned unchanged: same results, only slower. The compiled
function has first derivatives only with ``jacobian=True`` (CasADi's ``jac_<name>`` is
generated beside it); build any other derivative before compiling.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: C compiler command (module attribute so that tests can replace it).
COMPILER = "gcc"
FLAGS = ("-O2", "-shared", "-fPIC")
CACHE_ENV = "ACTIVESEAT_CACHE_DIR"


def cache_dir() -> Path:
    """``$ACTIVESEAT_CACHE_DIR``, else ``$XDG_CACHE_HOME/activeseat/casadi`` or ``~/.cache/...``.

    Returns
    -------
    Path
        The folder the compiled libraries are cached in (not created here).
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "activeseat" / "casadi"


def compiled(function: ca.Function, jacobian: bool = False) -> ca.Function:
    """``function`` loaded from a cached compiled library, or itself if that is not possible.

    Parameters
    ----------
    function : casadi.Function
        The function to compile (see the module docstring for the cache key).
    jacobian : bool, optional
        Also generate its first derivative (``jac_<name>``) in the library.

    Returns
    -------
    casadi.Function
        The external function from the library; ``function`` unchanged when the compiler is
        missing or compiling or loading fails (same results, only slower).
    """
    try:
        return ca.external(function.name(), str(_library(function, jacobian)))
    except (OSError, RuntimeError, subprocess.SubprocessError):
        return function


def _library(function: ca.Function, jacobian: bool) -> Path:
    """Path of the compiled library for ``function``, compiling it if it is not cached."""
    compiler = shutil.which(COMPILER)
    if compiler is None:
        raise OSError(f"C compiler {COMPILER!r} not found")
    # the serialised function determines the generated source and is several times cheaper
    key = "\n".join([ca.__version__, COMPILER, *FLAGS, str(jacobian), function.serialize()])
    digest = hashlib.sha256(key.encode()).hexdigest()[:24]
    directory = cache_dir()
    target = directory / f"{function.name()}-{digest}.so"
    if target.exists():
        return target
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    if jacobian:
        generator.add(function.jacobian())
    source = generator.dump()
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        c_file = Path(tmp) / f"{function.name()}.c"
        c_file.write_text(source)
        so_file = Path(tmp) / "lib.so"
        subprocess.run(
            [compiler, *FLAGS, str(c_file), "-o", str(so_file), "-lm"],
            check=True, capture_output=True, timeout=300,
        )
        os.replace(so_file, target)
    return target
