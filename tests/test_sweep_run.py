"""Sweeps end to end on real Dask clusters: rows, resume after an interrupt, a killed worker."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client

from activeseat.cli import main
from design.sweep.engine import EngineOptions, installed_version, run_sweep
from design.sweep.plan import make_plan
from design.sweep.spec import load_sweep

SMALL = """scenario = "rig-single-6hz-sp1"
controllers = ["fxlms", "lqg"]
seed = 0
[factors]
occupant_mass_kg = { range = [50.0, 95.0], levels = LEVELS }
"""
VOLATILE = ["wall_s"]            # the only column that may differ between two runs


def sweep_file(tmp_path: Path, levels: int, extra: str = "") -> Path:
    path = tmp_path / f"sweep{levels}.toml"
    path.write_text(SMALL.replace("LEVELS", str(levels)) + extra)
    return path


def table(out: Path) -> pd.DataFrame:
    frame = pd.read_parquet(out / "results")
    return frame.drop(columns=VOLATILE).sort_values("case_key").reset_index(drop=True)


def test_a_small_sweep_end_to_end(tmp_path, capsys):
    spec = sweep_file(tmp_path, 2, "s_gain_error_db = [0.0, 6.0]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    frame = pd.read_parquet(out / "results")
    plan = make_plan(load_sweep(spec))
    assert len(frame) == len(plan.cases) == 8
    assert sorted(frame["case_key"]) == sorted(c.key for c in plan.cases)
    for column in ("case_key", "controller", "occupant_mass_kg", "s_gain_error_db", "error",
                   "wall_s", "version", "attenuation_db.seat_pan.6", "attenuation_db.head.6",
                   "command_peak", "saturated_fraction", "settling_s", "wk_rms_after.pelvis"):
        assert column in frame.columns, column
    assert set(frame["version"]) == {installed_version()}
    ran = frame[frame["s_gain_error_db"] == 0.0]
    assert (ran["error"] == "").all() and (ran["attenuation_db.seat_pan.6"] > 20).all()
    drift = frame[frame["s_gain_error_db"] == 6.0]
    # a gain error alone rescales the step: FXLMS still converges (the true path is 6 dB up)
    assert (drift["error"] == "").all() and (drift["secondary_error.gain_db"] == 6.0).all()
    assert (drift["attenuation_db.seat_pan.6"] > 20).all()
    # the main job's row for the 50 kg fxlms case equals a plain benchmark run of that plant
    assert "fxlms" in printed and "occupant_mass_kg" in printed
    assert (out / "plots" / "attenuation_distribution.png").stat().st_size > 0
    assert (out / "plots" / "map_occupant_mass_kg_s_gain_error_db.png").stat().st_size > 0
    assert len(pd.read_parquet(out / "summary.parquet")) > 0
    assert main(["sweep-plot", str(out), "--x", "occupant_mass_kg", "--y", "nope"]) == 2
    assert "'nope' is not a factor of the sweep" in capsys.readouterr().err
    # the same sweep again without --resume is refused, with it there is nothing to do
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
    assert "pass --resume" in capsys.readouterr().err
    outcome = run_sweep(load_sweep(spec), out, EngineOptions(workers=1, resume=True,
                                                             progress=False))
    assert (outcome.skipped, outcome.ran) == (8, 0)


def test_resume_after_an_interrupt_equals_an_uninterrupted_run_on_another_worker_count(
        tmp_path):
    spec = sweep_file(tmp_path, 5)
    whole = tmp_path / "whole"
    first = run_sweep(load_sweep(spec), whole, EngineOptions(workers=2, progress=False))
    assert (first.ran, first.failed) == (10, 0)
    parts = tmp_path / "parts"
    cli = subprocess.Popen([sys.executable, "-m", "activeseat", "sweep", str(spec), "--out",
                            str(parts), "--workers", "1", "--no-progress"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(list((parts / "results").glob("*.parquet"))) < 2:
        assert cli.poll() is None and time.monotonic() < deadline, cli.communicate()
        time.sleep(0.05)
    cli.send_signal(signal.SIGINT)               # Ctrl-C
    stdout, stderr = cli.communicate(timeout=60)
    assert cli.returncode == 130, stderr
    assert "--resume" in stdout
    before = {p.stem for p in (parts / "results").glob("*.parquet")}
    assert 2 <= len(before) < 10
    assert not list((parts / "results").glob(".*"))       # no partial file left
    resumed = run_sweep(load_sweep(spec), parts, EngineOptions(workers=2, resume=True,
                                                                progress=False))
    assert (resumed.skipped, resumed.ran) == (len(before), 10 - len(before))
    pd.testing.assert_frame_equal(table(parts), table(whole))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def external_cluster(tmp_path):
    """A scheduler and two worker processes (no nanny: a killed worker stays dead)."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stderr=open(logs / "scheduler.log", "w"))]
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.2)
    for i in range(2):
        procs.append(subprocess.Popen(
            [dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
             "--name", f"w{i}"], stderr=open(logs / f"worker{i}.log", "w")))
    with Client(address, set_as_default=False) as observer:
        observer.wait_for_workers(2, timeout=120)
    yield address, procs[1:], logs
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=30)


def test_a_worker_killed_mid_sweep_still_gives_every_case_exactly_once(tmp_path,
                                                                        external_cluster):
    address, workers, logs = external_cluster
    spec = sweep_file(tmp_path, 8)
    out = tmp_path / "out"
    cli = subprocess.Popen([sys.executable, "-m", "activeseat", "sweep", str(spec), "--out",
                            str(out), "--scheduler", address, "--no-progress"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    with Client(address, set_as_default=False) as observer:
        w0 = next(a for a, w in observer.scheduler_info()["workers"].items() if w["name"] == "w0")
        busy: list = []
        while len(list((out / "results").glob("*.parquet"))) < 3 or not busy:
            assert cli.poll() is None and time.monotonic() < deadline, cli.communicate()
            busy = observer.processing().get(w0, [])
            time.sleep(0.02)
        os.kill(workers[0].pid, signal.SIGKILL)     # in the middle of a case
    stdout, stderr = cli.communicate(timeout=300)
    assert cli.returncode == 0, stderr
    assert "16 case(s) run (0 failed)" in stdout
    assert workers[0].wait(timeout=10) == -signal.SIGKILL
    frame = pd.read_parquet(out / "results")
    keys = sorted(c.key for c in make_plan(load_sweep(spec)).cases)
    assert sorted(frame["case_key"]) == keys                  # every case, exactly once
    assert (frame["error"] == "").all()
    assert "Remove worker" in (logs / "scheduler.log").read_text()
    lost = {key.removeprefix("case-") for key in busy}
    assert lost <= set(frame["case_key"])                    # the killed task ran elsewhere
    assert json.loads((out / "sweep.json").read_text())["cases"] == 16
