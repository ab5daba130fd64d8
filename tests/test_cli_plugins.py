"""Controller kinds and plants of an installed distribution (entry points ``activeseat.controllers``
and ``activeseat.plants``) reach the command line; a broken plug-in is a one-line error."""

import dataclasses
import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest
from test_extension import TOY_GAIN

from activeseat.cli import main
from design import plugins
from design.controllers import CONTROLLER_KINDS

ROOT = Path(__file__).resolve().parents[1]

PLUGIN_MODULE = '''"""A plug-in's controller kind and plant (the examples of test_extension)."""
import dataclasses

from test_extension import TOY_GAIN, TOY_PLANT

KIND = dataclasses.replace(TOY_GAIN, name="toy-plugin-gain", code=91,
                           description="proportional feedback from a plug-in")
PLANT = dataclasses.replace(TOY_PLANT, name="toy-plugin-plant")
'''
ENTRY_POINTS = """[activeseat.controllers]
toy-plugin-gain = toy_plugin:KIND

[activeseat.plants]
toy-plugin-plant = toy_plugin:PLANT
"""


def _install(site: Path) -> None:
    """What an installer leaves for the distribution ``toy-plugin`` (its module and its
    dist-info with METADATA, entry_points.txt and RECORD); ``pip install --no-build-isolation``
    cannot build it here (the venv has no ``wheel``), and importlib.metadata reads only this."""
    site.mkdir()
    (site / "toy_plugin.py").write_text(PLUGIN_MODULE)
    info = site / "toy_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    (info / "RECORD").write_text("toy_plugin.py,,\ntoy_plugin-0.1.dist-info/METADATA,,\n"
                                 "toy_plugin-0.1.dist-info/entry_points.txt,,\n"
                                 "toy_plugin-0.1.dist-info/RECORD,,\n")


def _activeseat(site: Path, *argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT),
                                                        str(ROOT / "tests")])}
    return subprocess.run([sys.executable, "-m", "activeseat", *argv], env=env, cwd=site,
                          capture_output=True, text=True, timeout=300)


def test_a_kind_and_a_plant_from_an_installed_entry_point_reach_the_cli(tmp_path):
    site = tmp_path / "site"
    _install(site)
    shown = _activeseat(site, "design", "--help")
    assert shown.returncode == 0, shown.stderr
    text = " ".join(shown.stdout.split())
    assert "toy-plugin-gain," in text or "toy-plugin-gain}" in text   # a --controller choice
    assert "toy-plugin-gain (proportional feedback from a plug-in): loop_gain=float (5.0)" in text
    out = tmp_path / "toy.csv"
    recorded = _activeseat(site, "record", "--plant", "toy-plugin-plant", "--base-rms", "1",
                           "--duration-s", "0.5", "--out", str(out))
    assert recorded.returncode == 0, recorded.stderr
    # (the kind registered as toy-plugin-plant builds test_extension's toy-plant)
    assert "recorded 500 samples of toy-plant (error)" in recorded.stdout and out.is_file()
    # without the distribution on the path the kind is unknown
    plain = subprocess.run([sys.executable, "-m", "activeseat", "design", "--help"],
                           env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert plain.returncode == 0 and "toy-plugin-gain" not in plain.stdout


CLASHING = dataclasses.replace(TOY_GAIN, name="clashing", code=1)   # fxlms's code


@pytest.fixture
def entry_points(monkeypatch):
    """Set the entry points ``load_plugins`` sees (group -> [(name, value)])."""
    def use(points: dict):
        monkeypatch.setattr(plugins, "entry_points", lambda group: [
            EntryPoint(name, value, group) for name, value in points.get(group, [])])
        plugins.load_plugins.cache_clear()

    yield use
    plugins.load_plugins.cache_clear()
    CONTROLLER_KINDS.pop("clashing", None)


@pytest.mark.parametrize("value, fragment", [
    ("no_such_module_of_activeseat", "ModuleNotFoundError: No module named"),
    ("test_cli_plugins:MISSING", "AttributeError"),
    ("test_cli_plugins:CLASHING", "ValueError: controller code 1 is taken by 'fxlms'"),
])
def test_a_broken_plug_in_is_one_line_naming_it(entry_points, capsys, value, fragment):
    entry_points({plugins.CONTROLLER_GROUP: [("broken", value)]})
    assert main(["design", "--help"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("activeseat: error: plug-in 'broken' (activeseat.controllers = ")
    assert fragment in err and "\n" not in err
    assert "clashing" not in CONTROLLER_KINDS


def test_plug_ins_are_loaded_once(entry_points, monkeypatch):
    calls = []

    def register_twice_fails():
        calls.append(1)

    monkeypatch.setattr(sys.modules[__name__], "REGISTER", register_twice_fails, raising=False)
    entry_points({plugins.PLANT_GROUP: [("counted", "test_cli_plugins:REGISTER")]})
    assert plugins.load_plugins() == ("activeseat.plants:counted",)
    assert plugins.load_plugins() == ("activeseat.plants:counted",)
    assert calls == [1]
