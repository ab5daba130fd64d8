"""Atomic file writing and file fingerprints, used by every layer that writes a file."""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from seatbase.errors import InputError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then rename.

    A reader never sees a partial file, and a failure leaves any earlier file untouched. Missing
    parent folders are created; the file gets the permissions an ordinary ``open()`` would give.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    data : bytes
        Its whole content.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        # mkstemp creates the file 0600; give it the permissions an ordinary open() would
        os.fchmod(fd, 0o666 & ~_current_umask())
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return target


def _current_umask() -> int:
    """The process's file-creation mask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    text : str
        Its whole content, encoded as UTF-8.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def _json_ready(value: Any) -> Any:
    """Convert numpy scalars and arrays to plain Python; refuse NaN and infinity."""
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if hasattr(value, "tolist"):
        return _json_ready(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"refusing to write a non-finite number ({value}) to JSON")
    return value


def atomic_write_json(path: str | os.PathLike, payload: Any) -> Path:
    """Write ``payload`` as indented JSON atomically (numpy values converted, NaN refused).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    payload : Any
        JSON-ready data; numpy scalars and arrays become plain numbers and lists, dict keys
        strings.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    ValueError
        If ``payload`` holds NaN or infinity (nothing is written).
    """
    text = json.dumps(_json_ready(payload), indent=2, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def read_text(path: str | os.PathLike) -> str:
    """Read a UTF-8 text file; a missing or unreadable file is a one-line InputError.

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    InputError
        If the file is missing, is a folder or is not UTF-8 text.
    """
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None


def read_json(path: str | os.PathLike) -> Any:
    """Read a JSON file; a missing, truncated or corrupt file is a one-line InputError.

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.

    Returns
    -------
    Any
        The decoded JSON value.

    Raises
    ------
    InputError
        If the file is missing or unreadable (:func:`read_text`) or is not valid JSON.
    """
    try:
        return json.loads(read_text(path))
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON (truncated or corrupt?): {error.msg} at line "
                         f"{error.lineno}") from None


def sha256_of_file(path: str | os.PathLike) -> str:
    """Return the hexadecimal SHA-256 digest of a file's bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file to hash (read in 1 MiB chunks).

    Returns
    -------
    str
        The 64-character hexadecimal digest.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()
