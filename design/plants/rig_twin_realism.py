"""The validated rig twin's realism: the xPC signal chain's units, noise and imperfections.

The values come from ``rig_twin.toml`` [validated] (thesis 5.2.3); the ``rig-twin`` plant with
``realism="validated"`` (:func:`design.plants.rig_twin.rig_twin`) and the ``rig-twin-pitch``
plant add them to the ideal twin's slots.
"""

from __future__ import annotations

from design.plants.rig_twin_kernel import (
    RP_DAC_MAX,
    RP_DAC_Q,
    RP_DELTA_G,
    RP_FB,
    RP_FG,
    RP_FNOISE,
    RP_GAIN,
    RP_Q,
    RP_REAL,
)
from seatbase.units import GRAVITY_M_S2


def sensor_volts_per_m_s2(cfg: dict) -> float:
    """The xPC input volts per m/s^2 of an accelerometer channel (validated twin).

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.

    Returns
    -------
    float
        Sensitivity (V/g) times conditioner gain over g, in V per m/s^2.
    """
    val = cfg["validated"]
    return float(val["sensitivity_v_per_g"]) * float(val["conditioner_gain"]) / GRAVITY_M_S2


def xpc_variance_v2(cfg: dict, key: str) -> float:
    """A noise variance of [validated] given in the xPC signal's unit as the command's V^2.

    The TOML gives it in N^2 per actuator (thesis 5.2.3); it is divided by the drive's N per V
    squared.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    key : str
        The variance's key in [validated].

    Returns
    -------
    float
        The variance in V^2.
    """
    val = cfg["validated"]
    return float(val[key]) / float(val["drive_gain_n_per_v"]) ** 2


def _realism_parameters(cfg: dict, measurement_noise: bool) -> dict[int, float]:
    """The ``RP_*`` slots of the validated twin's effects (``rig_twin.toml`` [validated],
    [calibration]); the noise and quantisation of the sensors are replaced by its own."""
    val = cfg["validated"]
    vmax = float(val["dac_range_v"])
    adc_step = 2.0 * float(val["adc_range_v"]) / 2.0 ** int(val["adc_bits"])
    return {
        RP_REAL: 1.0,
        RP_GAIN: float(cfg["actuator"]["count"]) * float(val["drive_gain_n_per_v"]),
        RP_DAC_Q: 2.0 * vmax / 2.0 ** int(val["dac_bits"]),
        RP_DAC_MAX: vmax,
        RP_FNOISE: float(val["force_noise_rms_n"]),
        RP_FG: float(val["guide_friction_n"]),
        RP_DELTA_G: float(val["guide_presliding_m"]),
        RP_FB: float(val["backlash_force_n"]),
        RP_Q: adc_step / sensor_volts_per_m_s2(cfg) if measurement_noise else 0.0,
    }
