"""The multichannel benchmark on rig-bounce-pitch (validated twin): the 2x2 FXLMS against the
single-channel FXLMS driving both actuators alike; the drives' electrical power in the records."""

from __future__ import annotations

import pytest

from activeseat.cli import main
from design.benchmark import controllers_for, resolve_scenario, simulate_run
from seatbase.errors import InputError

SCENARIO = "rig-bounce-pitch"


@pytest.fixture(scope="module")
def records():
    return {c: simulate_run(SCENARIO, c, 0).record
            for c in ("fxlms-mc", "fxlms-mc-online", "fxlms")}


def test_all_means_the_multichannel_kinds_and_the_ganged_comparison():
    assert controllers_for(resolve_scenario(SCENARIO)) == ("fxlms-mc", "fxlms-mc-online",
                                                           "lqg-mc", "fxlms")
    assert "fxlms-mc" not in controllers_for(resolve_scenario("rig-single-6hz-sp1"))


@pytest.mark.parametrize("controller, bound_db", [("fxlms-mc", 20.0),
                                                  ("fxlms-mc-online", 15.0)])
def test_two_by_two_fxlms_reduces_heave_and_pitch_at_every_target(records, controller,
                                                                   bound_db):
    record = records[controller]
    assert record["error_sensors"] == ["seat_pan_front", "seat_pan_rear"]
    assert not record["ganged"] and record["watchdog_events"] == 0
    for dof in ("seat_pan_heave", "seat_pan_pitch"):
        for f in ("6", "12"):
            assert record["attenuation_db"][dof][f] >= bound_db, (dof, f)
            assert record["attenuation_peak_db"][dof][f] >= bound_db, (dof, f)


def test_actuators_driven_alike_cancel_heave_but_leave_pitch(records):
    record = records["fxlms"]
    assert record["ganged"]
    assert record["command_peak_per_channel"][0] == record["command_peak_per_channel"][1]
    for f in ("6", "12"):
        assert record["attenuation_db"]["seat_pan_heave"][f] >= 20.0
        assert abs(record["attenuation_db"]["seat_pan_pitch"][f]) <= 3.0


def test_a_multichannel_kind_on_a_single_channel_plant_is_refused(capsys):
    with pytest.raises(InputError, match="multichannel kind"):
        simulate_run("rig-single-6hz-sp1", "fxlms-mc", 0)
    assert main(["benchmark", "--scenario", "rig-single-6hz-sp1",
                 "--controller", "fxlms-mc"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "single-channel" in err[0]


@pytest.mark.parametrize("controller", ["fxlms-mc", "fxlms"])
def test_records_carry_the_drives_electrical_power(records, controller):
    record = records[controller]
    idle = record["electrical_power_idle_w"]
    assert idle == 10.0                          # two drives at 5 W quiescent (rig_twin.toml)
    assert record["electrical_power_mean_w"] > idle
    assert record["electrical_power_peak_w"] > record["electrical_power_mean_w"]
    # from switch-on (10 s) to the end (40 s): at least the idle drives' energy
    assert record["electrical_energy_j"] > idle * 30.0
    assert record["power_model"].startswith("rig-twin-pitch drives: 2 actuators")
