"""Lab file formats give the identical identified path; bad input exits 2 writing nothing."""

import json

import h5py
import numpy as np
import pytest
import pyuff
from cli_checks import expect_bad
from nptdms import ChannelObject, TdmsWriter
from scipy import io
from sysid_synthetic import close_pair, multisine_record

from activeseat.cli import main
from seatbase.errors import InputError
from sysid.lab_files import read_frf_uff58, read_measurement, write_frf_uff58
from sysid.timeseries import write_recording

FS = 400.0
NAMES = ("force", "acc1", "acc2", "acc3")
UNITS = {"force": "N", "acc1": "m/s^2", "acc2": "m/s²", "acc3": "m/s2"}


@pytest.fixture(scope="module")
def record():
    """Three outputs of a multisine test; values rounded to the 12 significant digits an ASCII
    universal file holds (format E20.11), so that every format holds the same numbers."""
    u, y = multisine_record(close_pair(FS), 10.0, 6, noise=0.05)
    return {name: np.array([float(f"{v:.11e}") for v in values])
            for name, values in zip(NAMES, [u, *y], strict=True)}


def _csv(path, data):
    write_recording(path, FS, data, UNITS, digits=17)


def _mat5(path, data):
    io.savemat(path, {**data, "fs_hz": FS, "units": UNITS})


def _mat73(path, data):
    """As MATLAB's save -v7.3 lays it out: HDF5 after a 512-byte block with the MAT header."""
    with h5py.File(path, "w", userblock_size=512) as handle:
        for name, values in data.items():
            handle.create_dataset(name, data=values[:, None])
        handle.create_dataset("fs_hz", data=np.array([[FS]]))
        group = handle.create_group("units")
        for name, unit in UNITS.items():
            group.create_dataset(name, data=np.array([ord(c) for c in unit], np.uint16))
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 ."
    with open(path, "r+b") as handle:
        handle.write(header.ljust(116) + b"\0" * 8 + b"\x00\x02IM")


def _tdms(path, data):
    with TdmsWriter(str(path)) as writer:
        writer.write_segment([
            ChannelObject("shaker", name, values, properties={
                "wf_increment": 1 / FS, "unit_string": UNITS[name]})
            for name, values in data.items()])


def _uff(path, data):
    sets = [pyuff.prepare_58(binary=0, id1=name, id2="", id3="", id4="", id5="", func_type=1,
                             rsp_node=i + 1, rsp_dir=3, ref_node=0, ref_dir=0, ord_data_type=4,
                             abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=1 / FS,
                             abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
                             ordinate_spec_data_type=8, ordinate_axis_units_lab=UNITS[name],
                             orddenom_spec_data_type=0, orddenom_axis_units_lab="",
                             z_axis_spec_data_type=0, z_axis_axis_units_lab="",
                             data=values, x=np.arange(values.size) / FS)
            for i, (name, values) in enumerate(data.items())]
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")


WRITERS = {".csv": _csv, ".mat": _mat5, "-v73.mat": _mat73, ".tdms": _tdms, ".uff": _uff}


@pytest.mark.parametrize("suffix", list(WRITERS))
def test_each_format_reads_back_identically(tmp_path, record, suffix):
    path = tmp_path / f"rec{suffix}"
    WRITERS[suffix](path, record)
    rec = read_measurement(path, list(NAMES))
    assert rec.fs_hz == FS and rec.units["acc2"] == "m/s^2" and rec.units["force"] == "N"
    for name in NAMES:
        np.testing.assert_array_equal(rec.channel(name), record[name])


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory, record):
    folder = tmp_path_factory.mktemp("csv")
    _csv(folder / "rec.csv", record)
    out = folder / "P.json"
    assert main(["identify", "--data", str(folder / "rec.csv"), "--input", "force", "--output",
                 "acc1,acc2,acc3", "--method", "modal", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("suffix", [".mat", "-v73.mat", ".tdms", ".uff"])
def test_each_format_gives_the_csv_path(tmp_path, record, csv_path, suffix):
    path = tmp_path / f"rec{suffix}"
    WRITERS[suffix](path, record)
    out = tmp_path / "P.json"
    assert main(["identify", "--data", str(path), "--input", "force", "--output",
                 "acc1,acc2,acc3", "--method", "modal", "--out", str(out)]) == 0
    got, want = json.loads(out.read_text()), json.loads(csv_path.read_text())
    for doc in (got, want):
        doc.pop("data")
    assert got == want


def test_frf_written_as_uff58_and_identified(tmp_path, record):
    frf_path = tmp_path / "frf.uff"
    assert main(["spectra", "--data", str(_write(tmp_path, record)), "--input", "force",
                 "--output", "acc1,acc2,acc3", "--out", str(tmp_path / "F.json"), "--uff",
                 str(frf_path)]) == 0
    frf = read_frf_uff58(frf_path)
    assert frf.outputs == ("acc1", "acc2", "acc3") and frf.units["acc1"] == "(m/s^2)/N"
    spectra = json.loads((tmp_path / "F.json").read_text())
    np.testing.assert_allclose(np.abs(frf.h[0]), spectra["frf"]["acc1"]["mag"], rtol=1e-6)
    out = tmp_path / "P.json"
    assert main(["identify", "--data", str(frf_path), "--method", "modal", "--out",
                 str(out)]) == 0
    f = json.loads(out.read_text())["modes"]["frequency_hz"]
    np.testing.assert_allclose(f, close_pair(FS).frequency_hz, rtol=0.005)


def _write(folder, record):
    path = folder / "rec.csv"
    _csv(path, record)
    return path


def test_write_frf_refuses_nothing_silently(tmp_path):
    write_frf_uff58(tmp_path / "a.uff", [1.0, 2.0, 3.0], [[1 + 1j, 2, 3j]], "u", ["y"])
    assert read_frf_uff58(tmp_path / "a.uff").h.shape == (1, 3)
    with pytest.raises(InputError, match="'z'"):
        read_frf_uff58(tmp_path / "a.uff", ["z"])


@pytest.mark.parametrize("suffix", [".mat", "-v73.mat", ".tdms", ".uff"])
def test_missing_channel(tmp_path, capsys, record, suffix):
    path = tmp_path / f"rec{suffix}"
    WRITERS[suffix](path, record)
    out = tmp_path / "P.json"
    expect_bad(capsys, ["identify", "--data", str(path), "--input", "force", "--output",
                         "acc4", "--method", "modal", "--out", str(out)], out, "'acc4'")


def test_mismatched_lengths_rates_and_units(tmp_path, capsys, record):
    out = tmp_path / "P.json"
    short = dict(record, acc1=record["acc1"][:-5])
    io.savemat(tmp_path / "short.mat", {**short, "fs_hz": FS})
    expect_bad(capsys, ["identify", "--data", str(tmp_path / "short.mat"), "--input", "force",
                         "--output", "acc1", "--method", "modal", "--out", str(out)], out,
                "differ in length")
    with TdmsWriter(str(tmp_path / "rates.tdms")) as writer:
        writer.write_segment([
            ChannelObject("g", "force", record["force"], properties={"wf_increment": 1 / FS}),
            ChannelObject("g", "acc1", record["acc1"], properties={"wf_increment": 2 / FS})])
    expect_bad(capsys, ["identify", "--data", str(tmp_path / "rates.tdms"), "--input", "force",
                         "--output", "acc1", "--method", "modal", "--out", str(out)], out,
                "sampled at")
    write_recording(tmp_path / "unit.csv", FS, {"force": record["force"], "acc1": record["acc1"]},
                    {"force": "N", "acc1": "furlongs"})
    expect_bad(capsys, ["spectra", "--data", str(tmp_path / "unit.csv"), "--input", "force",
                         "--output", "acc1", "--out", str(out)], out, "'furlongs'")


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [(["--band", "20,40"], "not excited"), (["--band", "2,300"], "Nyquist"),
     (["--period-s", "7"], "does not divide")],
)
def test_bad_band_and_period_cli(tmp_path, capsys, record, extra, fragment):
    data = _write(tmp_path, record)
    out = tmp_path / "P.json"
    expect_bad(capsys, ["identify", "--data", str(data), "--input", "force", "--output",
                         "acc1", "--method", "modal", "--out", str(out), *extra], out, fragment)
