"""CONTROLLER.json schema and loader checks, design/export command line, .mat and C header."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import scipy.io
import scipy.signal

from activeseat.cli import main
from design import export
from design.controllers import design_controller
from design.runtime import Runtime
from sysid.paths import PathModel, save_path

FS = 1000.0


def _taps(num, den, delay, n=128):
    b, a, _ = scipy.signal.cont2discrete((num, den), 1 / FS, method="zoh")
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return np.r_[np.zeros(delay), scipy.signal.lfilter(np.ravel(b), a, impulse)][:n]


S_TAPS = _taps([1.2 * 157**2], [1, 2 * 0.2 * 157, 157**2], 1)
P_TAPS = _taps([75**2], [1, 2 * 0.35 * 75, 75**2], 0)


FREQUENCIES = {"fxlms": [4, 6, 8, 12], "fxlms-online": [6], "fxlms-broadband": None,
               "lqg": [6, 12], "ffpi": [6]}


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    folder = tmp_path_factory.mktemp("paths")
    s = folder / "S.json"
    p = folder / "P.json"
    save_path(s, PathModel("fir", FS, "u", "seat_pan", S_TAPS))
    save_path(p, PathModel("fir", FS, "base_accel", "seat_pan", P_TAPS))
    return s, p


@pytest.fixture(scope="module")
def designed(paths, tmp_path_factory):
    """One CONTROLLER.json per kind, written by the command line."""
    s, p = paths
    folder = tmp_path_factory.mktemp("controllers")
    out = {}
    for kind, frequencies in FREQUENCIES.items():
        extra = [] if frequencies is None else ["--frequencies", ",".join(map(str, frequencies))]
        target = folder / f"{kind}.json"
        code = main(["design", "--secondary", str(s), "--primary", str(p), "--controller", kind,
                     *extra, "--out", str(target)])
        assert code == 0, kind
        out[kind] = target
    return out


def _bad(capsys, argv, out_file, *needles):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("activeseat: error:") and "\n" not in err, err
    for needle in needles:
        assert needle in err, err
    assert not out_file.exists()
    return err


def test_every_designed_file_passes_the_schema_and_carries_provenance(designed, paths):
    s, p = paths
    for kind, file in designed.items():
        doc = json.loads(file.read_text())
        export.validate_document(doc)
        assert doc["controller"] == kind and doc["schema_version"] == 1
        roles = {item["role"]: item["sha256"] for item in doc["provenance"]["inputs"]}
        from seatbase.files import sha256_of_file

        assert roles["secondary"] == sha256_of_file(s)
        assert roles["primary"] == sha256_of_file(p)
        assert doc["output"]["name"] == "u" and doc["inputs"]["error"]["name"] == "seat_pan"
        assert doc["limits"]["command_limit"] == 1116.0


def test_design_json_runtime_equals_the_in_memory_controller(designed):
    n = 3000
    t = np.arange(n) / FS
    rng = np.random.default_rng(3)
    error = np.sin(2 * np.pi * 6 * t) + 0.1 * rng.standard_normal(n)
    reference = np.sin(2 * np.pi * 6 * t + 0.3)
    for kind, file in designed.items():
        rt = Runtime.load(file)
        twin = design_controller(kind, PathModel("fir", FS, "u", "seat_pan", S_TAPS),
                                 PathModel("fir", FS, "base_accel", "seat_pan", P_TAPS),
                                 frequencies_hz=FREQUENCIES[kind])
        np.testing.assert_array_equal(rt.controller.params, twin.params)
        np.testing.assert_array_equal(rt.controller.initial_state, twin.initial_state)
        stepped = np.array([rt.step(e, r) for e, r in zip(error, reference, strict=True)])
        memory = np.array([twin.step(e, r) for e, r in zip(error, reference, strict=True)])
        np.testing.assert_array_equal(stepped, memory)
        rt.reset()
        np.testing.assert_array_equal(rt.run(error, reference), memory)
        assert rt.watchdog_events == 0 and rt.config["controller"] == kind


def _header_arrays(text: str) -> dict[str, np.ndarray]:
    out = {}
    for name, body in re.findall(r"static const double (\w+)\[\d+\] = \{(.*?)\};", text, re.S):
        values = [float("nan") if v.strip() == "NAN" else float(v) for v in body.split(",")]
        out[name] = np.array(values)
    return out


def test_mat_and_header_carry_the_same_numbers(designed, tmp_path, capsys):
    for kind, file in designed.items():
        header = tmp_path / f"{kind}.h"
        mat = tmp_path / f"{kind}.mat"
        assert main(["export", str(file), "--format", "c-header", "--out", str(header)]) == 0
        assert main(["export", str(file), "--format", "mat", "--out", str(mat)]) == 0
        ctrl = Runtime.load(file).controller
        arrays = _header_arrays(header.read_text())
        np.testing.assert_array_equal(arrays["AS_PARAMS"], ctrl.params)
        np.testing.assert_array_equal(arrays["AS_STATE_INIT"], ctrl.initial_state)
        loaded = scipy.io.loadmat(mat)
        np.testing.assert_array_equal(loaded["params"].ravel(), ctrl.params)
        np.testing.assert_array_equal(loaded["state_init"].ravel(), ctrl.initial_state)
        assert float(loaded["fs_hz"].ravel()[0]) == FS
        for name, values in export.named_arrays(ctrl).items():
            cname = "AS_COEF_" + re.sub(r"[^0-9A-Za-z]+", "_", name).strip("_").upper()
            np.testing.assert_array_equal(arrays[cname], values.ravel())
            np.testing.assert_array_equal(loaded["coef_" + name].ravel(), values.ravel())
    capsys.readouterr()
    assert f"#define AS_FS_HZ {FS!r}" in (tmp_path / "fxlms.h").read_text()


def _mutated(designed, tmp_path, kind, change, text=None):
    doc = json.loads(designed[kind].read_text())
    change(doc)
    target = tmp_path / "bad.json"
    target.write_text(text if text is not None else json.dumps(doc))
    return target


def _set(path, value):
    def apply(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return apply


@pytest.mark.parametrize(
    ("kind", "change", "needles"),
    [
        ("fxlms", _set(["schema_version"], 2), ["schema_version", "not supported"]),
        ("fxlms", lambda d: d.pop("fs_hz"), ["fs_hz"]),
        ("fxlms", lambda d: d["coefficients"].pop("step_sizes"), ["step_sizes"]),
        ("fxlms", _set(["coefficients", "step_sizes", 1], float("nan")),
         ["coefficients.step_sizes[1]", "NaN"]),
        ("lqg", _set(["coefficients", "K", 0], float("inf")), ["coefficients.K[0]", "NaN or inf"]),
        ("fxlms", _set(["coefficients", "secondary_tap_count"], 99), ["secondary_taps", "99"]),
        ("fxlms", _set(["coefficients", "leakage"], [0.0]), ["leakage", "4 sub-controllers"]),
        ("fxlms-online", _set(["coefficients", "online", "fblms_block_length"], 64),
         ["fblms_block_length"]),
        ("lqg", _set(["coefficients", "K"], [0.0]), ["coefficients.K", "shape"]),
        ("lqg", lambda d: d["coefficients"].update(K=[-50.0 * k for k in d["coefficients"]["K"]]),
         ["LQG closed loop is unstable"]),
        ("ffpi", _set(["coefficients", "lead_lag", "pole"], 1.2), ["lead_lag.pole", "unstable"]),
        ("fxlms", _set(["controller"], "magic"), ["controller"]),
        ("fxlms", _set(["coefficients", "frequencies_hz", 0], 700.0), ["700", "Nyquist"]),
    ],
)
def test_bad_controller_files_are_refused_naming_the_field(
    designed, tmp_path, capsys, kind, change, needles
):
    bad = _mutated(designed, tmp_path, kind, change)
    out = tmp_path / "out.h"
    _bad(capsys, ["export", str(bad), "--format", "c-header", "--out", str(out)], out, *needles)


def test_truncated_and_missing_controller_files_are_refused(designed, tmp_path, capsys):
    text = designed["fxlms"].read_text()
    bad = tmp_path / "cut.json"
    bad.write_text(text[: len(text) // 2])
    out = tmp_path / "o.mat"
    _bad(capsys, ["export", str(bad), "--format", "mat", "--out", str(out)], out, "not valid JSON")
    _bad(capsys, ["export", str(tmp_path / "none.json"), "--format", "mat", "--out", str(out)],
         out, "not found")
    with pytest.raises(Exception, match="schema_version"):
        Runtime.load(_mutated(designed, tmp_path, "fxlms", _set(["schema_version"], 0)))


def test_bad_design_requests_are_one_line_errors(paths, tmp_path, capsys):
    s, _ = paths
    out = tmp_path / "C.json"
    base = ["design", "--secondary", str(s), "--out", str(out)]
    _bad(capsys, [*base, "--controller", "fxlms", "--frequencies", "4,600"], out, "Nyquist")
    _bad(capsys, [*base, "--controller", "fxlms", "--frequencies", "6", "--step-size", "5"],
         out, "step_size", "7.21")
    _bad(capsys, [*base, "--controller", "fxlms", "--frequencies", "six"], out, "--frequencies")
    _bad(capsys, [*base, "--controller", "nope", "--frequencies", "6"], out, "controller")
    _bad(capsys, [*base, "--controller", "ffpi", "--frequencies", "6"], out, "primary")
    _bad(capsys, [*base, "--controller", "fxlms", "--frequencies", "6", "--harmonics", "1"],
         out, "--harmonics")
    notch = np.zeros(64)
    notch[[1, 2, 3]] = [1.0, -2 * np.cos(2 * np.pi * 50 / FS), 1.0]
    s_notch = tmp_path / "S_notch.json"
    save_path(s_notch, PathModel("fir", FS, "u", "seat_pan", notch))
    _bad(capsys, ["design", "--secondary", str(s_notch), "--controller", "fxlms",
                  "--frequencies", "50", "--out", str(out)], out, "no gain at 50 Hz")
    no_taps = tmp_path / "S_empty.json"
    doc = json.loads(s.read_text())
    doc["taps"] = []
    no_taps.write_text(json.dumps(doc))
    _bad(capsys, ["design", "--secondary", str(no_taps), "--controller", "fxlms",
                  "--frequencies", "6", "--out", str(out)], out, "taps")
    doc.pop("taps")
    no_taps.write_text(json.dumps(doc))
    _bad(capsys, ["design", "--secondary", str(no_taps), "--controller", "fxlms",
                  "--frequencies", "6", "--out", str(out)], out, "taps")


def test_thesis_table_step_sizes_by_name(paths, tmp_path):
    s, _ = paths
    out = tmp_path / "C.json"
    assert main(["design", "--secondary", str(s), "--controller", "fxlms", "--frequencies",
                 "4,6,8,12", "--step-size", "table-8.1-offline", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["coefficients"]["step_sizes"] == [5e-3, 5e-3, 1e-4, 2e-4]
    assert doc["coefficients"]["step_normalized"] is False


def test_the_schema_is_a_valid_draft_2020_12_schema():
    import jsonschema

    jsonschema.Draft202012Validator.check_schema(export.schema())
