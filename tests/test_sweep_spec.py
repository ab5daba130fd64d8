"""SWEEP.toml checks, design of experiments and case keys (no cluster: fast)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from activeseat.cli import main
from design.sweep import engine
from design.sweep.plan import make_plan
from design.sweep.spec import load_sweep
from seatbase.errors import InputError

HEAD = 'scenario = "rig-single-6hz-sp1"\ncontrollers = ["fxlms", "lqg"]\n'


def write(tmp_path: Path, body: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(body)
    return path


def plan_of(tmp_path, body):
    return make_plan(load_sweep(write(tmp_path, body)))


def test_full_factorial_is_every_combination_per_controller(tmp_path):
    plan = plan_of(tmp_path, HEAD + "[factors]\noccupant_mass_kg = { range = [50.0, 90.0], "
                   "levels = 3 }\ntone_hz = [5.0, 6.0]\n")
    assert len(plan.cases) == 2 * 3 * 2
    combos = {(c.controller, dict(c.factors)["occupant_mass_kg"], dict(c.factors)["tone_hz"])
              for c in plan.cases}
    assert len(combos) == 12
    assert {m for _, m, _ in combos} == {50.0, 70.0, 90.0}


def test_a_design_factor_applies_only_to_the_controllers_that_take_it(tmp_path):
    plan = plan_of(tmp_path, HEAD + "[factors]\nstep_size = [1e-3, 2e-3, 4e-3]\n")
    by = {c: [dict(x.factors)["step_size"] for x in plan.cases if x.controller == c]
          for c in ("fxlms", "lqg")}
    assert sorted(by["fxlms"]) == [1e-3, 2e-3, 4e-3]
    assert by["lqg"] == [None]          # lqg takes no step size: one case, not three copies


def test_case_keys_are_stable_and_name_the_inputs(tmp_path):
    body = HEAD + "seed = 3\n[factors]\noccupant_mass_kg = [60.0, 80.0]\n"
    first = plan_of(tmp_path, body)
    again = plan_of(tmp_path, "# a comment changes nothing\n" + body)
    assert [c.key for c in first.cases] == [c.key for c in again.cases]
    assert first.fingerprint == again.fingerprint
    other = plan_of(tmp_path, body.replace("seed = 3", "seed = 4"))
    assert not {c.key for c in first.cases} & {c.key for c in other.cases}
    payload = json.loads(first.cases[0].payload)
    assert payload == {"plant": "rig-twin", "scenario": "rig-single-6hz-sp1",
                       "controller": "fxlms", "seed": 3, "occupant_mass_kg": 60.0}


def test_latin_hypercube_is_seeded_and_stratified(tmp_path):
    body = ('scenario = "rig-single-6hz-sp1"\ncontrollers = ["lqg"]\n'
            'design = "latin-hypercube"\nsamples = 20\nseed = 7\n[factors]\n'
            'occupant_mass_kg = { range = [40.0, 120.0] }\n'
            'tone_hz = { distribution = "normal", mean = 6.0, std = 1.0, bounds = [4.0, 8.0] }\n')
    plan = plan_of(tmp_path, body)
    masses = np.array([dict(c.factors)["occupant_mass_kg"] for c in plan.cases])
    strata = np.floor((masses - 40.0) / 80.0 * 20).astype(int)
    assert sorted(strata) == list(range(20))          # one sample in each twentieth
    tones = np.array([dict(c.factors)["tone_hz"] for c in plan.cases])
    assert np.all((tones >= 4.0) & (tones <= 8.0))
    assert [c.key for c in plan_of(tmp_path, body).cases] == [c.key for c in plan.cases]
    assert [c.key for c in plan_of(tmp_path, body.replace("seed = 7", "seed = 8")).cases] != [
        c.key for c in plan.cases]


def test_random_design_and_distribution_levels_are_reproducible(tmp_path):
    body = (HEAD + 'design = "random"\nsamples = 5\nseed = 1\n[factors]\n'
            'occupant_mass_kg = { distribution = "uniform", low = 50.0, high = 90.0, '
            'levels = 3 }\nseed = [0, 1]\n')
    plan = plan_of(tmp_path, body)
    levels = {dict(c.factors)["occupant_mass_kg"] for c in plan.cases}
    assert len(levels) <= 3 and all(50.0 <= m <= 90.0 for m in levels)
    assert [c.key for c in plan_of(tmp_path, body).cases] == [c.key for c in plan.cases]


def test_subject_csv_rows_become_body_parameters(tmp_path):
    fit = json.loads((Path(__file__).resolve().parents[1] / "datasets" / "fits" /
                      "gan2015-vertical-joint.json").read_text())["parameters"]
    header = "subject," + ",".join(fit)
    rows = [f"S1,{','.join(str(v) for v in fit.values())}",
            f"S2,{','.join(str(v * (1.05 if k == 'k1' else 1.0)) for k, v in fit.items())}"]
    write(tmp_path, "\n".join([header, *rows]) + "\n", "subjects.csv")
    sweep = load_sweep(write(tmp_path, HEAD + '[factors]\nsubject = { csv = "subjects.csv" }\n'))
    assert sweep.factor_columns[0] == "subject"
    assert "body.k1" in sweep.factor_columns
    plan = make_plan(sweep)
    k1 = sorted(dict(c.factors)["body.k1"] for c in plan.cases if c.controller == "lqg")
    assert k1 == pytest.approx([fit["k1"], 1.05 * fit["k1"]])


BAD = [
    ("colour = 3\n", "unknown key 'colour'"),
    ("[factors]\nwind_speed = [1.0]\n", "unknown factor 'wind_speed'"),
    ("[factors]\noccupant_mass_kg = { range = [90.0, 50.0], levels = 3 }\n", "empty range"),
    ("[factors]\noccupant_mass_kg = { values = [] }\n", "non-empty list"),
    ("[factors]\noccupant_mass_kg = { range = [30.0, 90.0], levels = 3 }\n", "outside 40-120 kg"),
    ("[factors]\noccupant_mass_kg = { distribution = \"normal\", mean = 70.0, std = 5.0, "
     "bounds = [50.0, 90.0], levels = 4 }\n", "a distribution needs a seed"),
    ("[factors]\noccupant_mass_kg = { distribution = \"normal\", mean = 70.0, std = 5.0, "
     "levels = 4 }\nseed = [0]\n", "outside 40-120 kg (give bounds"),
    ('design = "latin-hypercube"\nsamples = 4\n[factors]\ntone_hz = { range = [4.0, 8.0] }\n',
     "needs a seed"),
    ("[factors]\noccupant_mass_kg = { range = [50.0, 90.0] }\n", "needs levels"),
    ("[factors]\nbody.k9 = [1.0]\n", "has no parameter 'k9'"),
    ("[factors]\nbody.k1 = [1.0]\n", "outside 5000-200000"),
    ("[factors]\neffort_weight = { values = [1.0], controllers = [\"ffpi\"] }\n",
     "'ffpi' is not one of the sweep's controllers that take effort_weight"),
    ("[factors]\ntone_hz = [6.0]\n[options]\ntone_hz = 5.0\n", "tone_hz given twice"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_sweep_files_are_one_line_input_errors(tmp_path, extra, message):
    head, sep, factors = extra.partition("[factors]")
    body = HEAD + head + sep + factors
    with pytest.raises(InputError) as info:
        load_sweep(write(tmp_path, body))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_scenario_and_controller_are_refused(tmp_path):
    with pytest.raises(InputError, match="unknown scenario"):
        load_sweep(write(tmp_path, 'scenario = "nowhere"\ncontrollers = ["lqg"]\n'))
    with pytest.raises(InputError, match="unknown controller"):
        load_sweep(write(tmp_path, 'scenario = "rig-single-6hz-sp1"\ncontrollers = ["pid"]\n'))
    with pytest.raises(InputError, match="tone_hz needs a scenario with one fixed tone"):
        load_sweep(write(tmp_path, 'scenario = "rig-harmonics-4-6-8-12"\ncontrollers = ["lqg"]'
                                   '\n[factors]\ntone_hz = [5.0]\n'))


@pytest.mark.parametrize(("csv", "message"), [
    ("subject,m1\nS1,10\n", "missing"),
    (None, "outside its bounds"),
    ("", "not a readable CSV"),
])
def test_bad_subject_csv_is_refused(tmp_path, csv, message):
    fit = json.loads((Path(__file__).resolve().parents[1] / "datasets" / "fits" /
                      "gan2015-vertical-joint.json").read_text())["parameters"]
    if csv is None:
        values = {**fit, "k1": 9e9}
        csv = "subject," + ",".join(values) + "\nS1," + ",".join(map(str, values.values()))
    write(tmp_path, csv, "subjects.csv")
    with pytest.raises(InputError, match=message):
        load_sweep(write(tmp_path, HEAD + '[factors]\nsubject = { csv = "subjects.csv" }\n'))


def test_the_cli_refuses_bad_input_with_exit_2_and_writes_nothing(tmp_path, capsys):
    bad = write(tmp_path, HEAD + "[factors]\noccupant_mass_kg = { range = [90.0, 50.0], "
                "levels = 2 }\n")
    out = tmp_path / "out"
    assert main(["sweep", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "empty range" in err
    assert not out.exists()


def test_a_folder_of_another_sweep_is_refused_and_left_as_it_is(tmp_path, capsys):
    good = write(tmp_path, HEAD + "[factors]\noccupant_mass_kg = [60.0]\n")
    out = tmp_path / "out"
    out.mkdir()
    manifest = json.dumps({"format": engine.FORMAT, "fingerprint": "0" * 64,
                           "source": "other.toml", "version": engine.installed_version()})
    (out / engine.MANIFEST).write_text(manifest)
    for extra in ([], ["--resume"]):
        assert main(["sweep", str(good), "--out", str(out), *extra]) == 2
        assert "holds another sweep (from other.toml)" in capsys.readouterr().err
    assert (out / engine.MANIFEST).read_text() == manifest
    assert sorted(p.name for p in out.iterdir()) == [engine.MANIFEST]


def test_an_unreachable_scheduler_is_one_line_with_address_and_cause(tmp_path, capsys,
                                                                    monkeypatch):
    import socket

    with socket.socket() as s:           # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 2.0)
    good = write(tmp_path, HEAD + "[factors]\noccupant_mass_kg = [60.0]\n")
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{port}"
    assert main(["sweep", str(good), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert f"--scheduler {address}: cannot connect (" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_worker_of_another_version_refuses_and_the_client_refuses_it():
    with pytest.raises(engine.VersionMismatch, match=re.escape("the client 0.0.0-other")):
        engine.execute_case("{}", "0.0.0-other")

    class Cluster:
        def run(self, function):
            return {"tcp://a:1": function(), "tcp://b:2": "0.0.0-other"}

        def nthreads(self):
            return {"tcp://a:1": 1, "tcp://b:2": 1}

    with pytest.raises(InputError, match=re.escape("worker tcp://b:2 runs activeseat 0.0.0-other")):
        engine.check_worker_versions(Cluster(), engine.installed_version())
    assert engine.check_worker_versions(
        type("One", (Cluster,), {"run": lambda self, f: {"tcp://a:1": f()}})(),
        engine.installed_version()) == 2
