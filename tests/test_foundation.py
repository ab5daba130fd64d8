"""The shared foundation: one-line errors with exit code 2, atomic files, shipped data lookup."""

from __future__ import annotations

import json
import math

import pytest

from activeseat.cli import main
from seatbase.errors import InputError
from seatbase.files import atomic_write_json, sha256_of_file
from seatbase.shipped import datasets_dir


def test_unknown_subcommand_is_a_one_line_error(capsys):
    assert main(["no-such-command"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("activeseat: error:")
    assert len(err.strip().splitlines()) == 1


def test_atomic_json_refuses_nan_and_leaves_no_file(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(ValueError, match="non-finite"):
        atomic_write_json(target, {"x": math.nan})
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_json_round_trip_and_digest(tmp_path):
    import numpy as np

    target = atomic_write_json(tmp_path / "sub" / "out.json", {"a": np.arange(3), "b": 1.5})
    assert json.loads(target.read_text()) == {"a": [0, 1, 2], "b": 1.5}
    assert len(sha256_of_file(target)) == 64


def test_shipped_datasets_are_found():
    assert datasets_dir().is_dir()


def test_input_error_is_a_value_error():
    assert issubclass(InputError, ValueError)


def test_atomic_files_get_ordinary_permissions(tmp_path):
    import os
    import stat

    mask = os.umask(0o022)
    try:
        target = atomic_write_json(tmp_path / "out.json", {"a": 1})
    finally:
        os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o644
