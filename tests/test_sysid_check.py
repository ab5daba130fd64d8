"""activeseat check (exit 0 / 1 drift / 2 bad input) and conversion to scipy/python-control."""

import json

import numpy as np
import pytest
from scipy import signal
from sysid_synthetic import close_pair, multisine_record

from activeseat.cli import main
from sysid.convert import to_control, to_scipy
from sysid.paths import load_path
from sysid.timeseries import write_recording

FS = 400.0


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    folder = tmp_path_factory.mktemp("check")
    structure = close_pair(FS)
    u, y = multisine_record(structure, 10.0, 6, noise=0.05)
    write_recording(folder / "rec.csv", FS, {"force": u, "acc1": y[0], "acc2": y[1]},
                    {"force": "N", "acc1": "m/s^2", "acc2": "m/s^2"}, digits=17)
    out = folder / "P.json"
    assert main(["identify", "--data", str(folder / "rec.csv"), "--input", "force", "--output",
                 "acc1,acc2", "--method", "modal", "--out", str(out)]) == 0
    return folder, out


def test_check_same_and_drifted(paths, capsys):
    folder, base = paths
    assert main(["check", str(base), "--baseline", str(base)]) == 0
    doc = json.loads(base.read_text())
    doc["modes"]["frequency_hz"][1] *= 1.03
    drifted = folder / "drifted.json"
    drifted.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["check", str(drifted), "--baseline", str(base)]) == 1
    assert "mode 2 frequency" in capsys.readouterr().out.splitlines()[-1]
    assert main(["check", str(drifted), "--baseline", str(base), "--tolerance",
                 "frequency_percent=4"]) == 0


def test_check_fit_files_and_bad_input(tmp_path, capsys):
    fit = {"model": "m", "parameters": {"k": 100.0}, "standard_errors": {"k": 1.0},
           "gof": {"stht_mag": 0.9}}
    (tmp_path / "a.json").write_text(json.dumps(fit))
    fit["gof"]["stht_mag"] = 0.8
    (tmp_path / "b.json").write_text(json.dumps(fit))
    assert main(["check", str(tmp_path / "b.json"), "--baseline", str(tmp_path / "a.json")]) == 1
    assert main(["check", str(tmp_path / "b.json"), "--baseline", str(tmp_path / "a.json"),
                 "--tolerance", "speed=1"]) == 2
    assert "--tolerance" in capsys.readouterr().err


def test_conversions_match_the_path(paths):
    _, out = paths
    model = load_path(out)
    f = np.array([4.0, 8.06, 12.0])
    _, h_scipy = signal.freqresp(_siso(model), 2 * np.pi * f)
    _, h_fir = signal.freqz(model.taps, 1, worN=f, fs=FS)
    np.testing.assert_allclose(h_scipy, h_fir, rtol=0.05)
    sys_c = to_control(model)
    assert sys_c.noutputs == 2 and sys_c.output_labels == ["acc1", "acc2"]
    h_control = np.array([sys_c(2j * np.pi * fk)[0, 0] for fk in f])
    np.testing.assert_allclose(h_control, h_scipy, rtol=1e-9)


def _siso(model):
    ss = to_scipy(model)
    return signal.StateSpace(ss.A, ss.B, ss.C[:1], ss.D[:1])
