"""The sections of the ``activeseat run`` report, built only from the run's results.

Each ``_..._section`` turns one stage's results into a :class:`activeseat.report.Section`;
:func:`report_sections` lists them in the report's order and :func:`headline_findings` puts
the thesis's headline numbers beside this run's.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from activeseat.report import Section
from design.benchmark.terminal_table import format_bound
from design.sweep.pareto import metric_label

GOF_COLUMNS = ("stht_mag", "stht_phase", "dpmi_mag", "dpmi_phase", "apm_mag", "apm_phase")


def _percent(value) -> float | None:
    return None if value is None else 100.0 * value


def _read_png(path: str) -> bytes:
    with open(path, "rb") as handle:
        return handle.read()


def _fitting_section(fitting: dict) -> Section:
    section = Section("Biodynamic model fits (thesis chapter 3)")
    section.paragraphs.append(
        "GOF (%) = 100 (1 - sqrt(sum (ym - yc)^2 / (N - 2)) / |mean(ym)|), model phase aligned "
        "to the data by multiples of 360 degrees. 'ours' is computed in this run; 'thesis' is "
        "Table 3.5. The fore-and-aft thesis row does not reproduce (force sign of eq. 3.16/3.17, "
        "cb = 6210 N s/m outside its own bound; see datasets/README.md): it is shown, not tuned.")
    for direction, comparison in fitting["comparison"].items():
        rows = {}
        for row in comparison["rows"]:
            rows[f"{row['label']}: ours"] = {k: _percent(row["ours"].get(k)) for k in GOF_COLUMNS}
            if row["thesis"]:
                rows[f"{row['label']}: thesis"] = {k: _percent(row["thesis"].get(k))
                                                   for k in GOF_COLUMNS}
        table = pd.DataFrame.from_dict(rows, orient="index")
        table["mean"] = table.mean(axis=1)
        section.tables.append((f"{direction}: GOF %, ours beside Table 3.5", table))
    fits = pd.DataFrame.from_dict(
        {name: {**{k: _percent(fit["gof"].get(k)) for k in GOF_COLUMNS},
                "mean": _percent(fit["mean_gof"]), "wall_s": fit["wall_s"],
                "status": fit["status"]}
         for name, fit in fitting["fits"].items()}, orient="index")
    section.tables.append(("Fits of this run (GOF %)", fits))
    section.figures.extend((name, _read_png(path)) for name, path in fitting["plots"].items())
    return section


def _identification_section(identification: dict) -> Section:
    section = Section("Identified seat paths (rig twin)")
    section.paragraphs.append(
        f"White-noise recordings of the {identification['plant']} plant, written as sysid CSV "
        f"and identified from the files; error sensor {identification['error_sensor']}. "
        "Held-out fit % = 100 (1 - ||y - y_hat|| / ||y - mean y||) on the last 30 % of each "
        "record.")
    table = pd.DataFrame({"file": identification["paths"],
                          "held-out fit %": identification["fit_percent"]})
    section.tables.append(("Path files", table))
    section.figures.extend((f"{role} path", _read_png(path))
                           for role, path in identification["plots"].items())
    return section


def _design_section(design: dict) -> Section:
    section = Section("Exported controllers, run from their files")
    section.paragraphs.append(
        "Each controller was designed on the identified S and P files at 6 Hz, written as "
        "CONTROLLER.json, C header and .mat, then loaded back with Runtime.load and run in "
        "closed loop against the rig twin (rig-single-6hz-sp1): the numbers below are those "
        "of the exported files.")
    rows = {}
    for kind, entry in design["controllers"].items():
        record = entry["closed_loop"]
        row = {f"{sensor} 6 Hz dB": values.get("6")
               for sensor, values in record["attenuation_db"].items()}
        row.update(command_peak=record["command_peak"],
                   saturated_fraction=record["saturated_fraction"],
                   watchdog_events=record["watchdog_events"],
                   files=", ".join(entry["files"].values()))
        rows[kind] = row
    section.tables.append(("Exported controllers in closed loop",
                           pd.DataFrame.from_dict(rows, orient="index")))
    return section


def _prediction_section(design: dict) -> Section:
    section = Section("Predicted from the recordings, achieved by the loop")
    section.paragraphs.append(
        "The rig twin's white-noise recordings are treated as a user's: the plant identified "
        f"from them ({design['plant_file']}: S and P as FIR models, sensor noise from P's "
        "residual) predicts each exported controller's attenuation on rig-single-6hz-sp1; the "
        "twin's own closed loop gives the achieved value. The bound is the attenuation of the "
        "best causal linear feedforward filter from the base accelerometer on the same run "
        "(least-squares Wiener solution through S, 256 taps), on each plant; for a tone through "
        "a linear plant it is unlimited (>150). The identified plant is linear and sees the "
        "base as commanded: where the twin's table wander, friction and drive noise limit the "
        "loop, the prediction from files is optimistic by the difference shown.")
    rows = {}
    for kind, entry in design["controllers"].items():
        achieved, predicted = entry["closed_loop"], entry["predicted"]
        sensor = achieved["error_sensor"]
        rows[kind] = {
            "predicted 6 Hz dB": predicted["attenuation_db"]["error"]["6"],
            "achieved 6 Hz dB": achieved["attenuation_db"][sensor]["6"],
            "difference dB": (predicted["attenuation_db"]["error"]["6"]
                              - achieved["attenuation_db"][sensor]["6"]),
            "bound, identified plant dB": format_bound(predicted["bound_db"]["error"]["6"]),
            "bound, twin dB": format_bound(achieved["bound_db"][sensor]["6"]),
            "S_hat phase +- (95 %) deg": (entry["phase_uncertainty"]["phase_uncertainty_deg"][0]
                                          if entry["phase_uncertainty"].get("available")
                                          else None),
        }
    section.tables.append(("Prediction from files against the twin's closed loop",
                           pd.DataFrame.from_dict(rows, orient="index")))
    robust = design["robustness"]
    edge = robust["stability_edge"] or {}
    sides = "; ".join(f"{side} side: stable to {edge[side]['stable_deg']} deg, diverged at "
                      f"{edge[side]['diverged_deg']} deg" for side in ("negative", "positive")
                      if side in edge)
    section.paragraphs.append(
        f"Robustness of the exported fxlms on the identified plant ({robust['points']} runs, "
        f"{robust['path']}): the true S differs from S_hat by a gain and a phase at 6 Hz. "
        f"Stability edge at 0 dB: {sides or 'not found in the grid'}. The textbook condition "
        f"for slow adaptation is {robust['textbook']['condition']}.")
    section.figures.append(("Robustness map (attenuation over gain and phase error of S)",
                            _read_png(robust["plot"])))
    return section


def _benchmark_section(bench: dict) -> Section:
    section = Section("Controller benchmark (scenario suite)")
    section.paragraphs.append(
        "Attenuation (dB) at each target frequency from steady-state spectra, uncontrolled "
        "against controlled with the same seed, over the last seconds of each segment; "
        "settling = time to stay within 3 dB of the final attenuation, adaptation = time to "
        "first get within 3 dB of it (the thesis's spectrogram reading; largest over "
        "segments); "
        "Wk r.m.s. at the error sensor (ISO 2631-1), before -> after.")
    rows = []
    for r in bench["records"]:
        sensor = r["error_sensor"]
        att = r["attenuation_db"][sensor]
        rows.append({
            "scenario": r["scenario"], "controller": r["controller"], "error sensor": sensor,
            "attenuation dB": " ".join(f"{f}:{v:.1f}" for f, v in att.items()) or "-",
            "settling s": r["settling_s"], "adaptation s": r["adaptation_s"],
            "Wk rms before": r["wk_rms_before"][sensor], "Wk rms after": r["wk_rms_after"][sensor],
            "force peak N": r["command_peak"], "saturated": r["saturated_fraction"],
            "watchdog": r["watchdog_events"],
        })
    section.tables.append(("Benchmark records (BENCH.json)", pd.DataFrame(rows)))
    for name, paths in bench["plots"].items():
        section.figures.extend((f"{name}: {path.rsplit('_', 1)[-1][:-4]}", _read_png(path))
                               for path in paths)
    return section


def _reproduction_section(reproduction: dict) -> Section:
    section = Section("Section 7.6 reproduction: on-line identification of S(s)")
    section.paragraphs.append(
        "Thesis: off-line LMS and FBLMS both close to S; on-line with the 10 Hz tone, LMS "
        "'greatly corrupted', FBLMS 'generally good' (phase error below 90 degrees).")
    section.tables.append(("Misalignment and phase error", pd.DataFrame(reproduction["records"])))
    section.figures.append(("S and its estimates (Figures 7.9, 7.11)",
                            _read_png(reproduction["plot"])))
    return section


def _sweep_section(sweep: dict) -> Section:
    section = Section("Sweep: occupant mass 40-120 kg (Dask)")
    if not sweep.get("run"):
        section.paragraphs.append(f"The shipped sweep was {sweep.get('reason', 'not run')}.")
        return section
    section.paragraphs.append(
        f"{sweep['cases']} closed-loop cases of {sweep['spec']} on the embedded Dask cluster "
        f"({sweep['failed']} failed), one Parquet row each under {sweep['results']}: the "
        "quantiles of attenuation at the error sensor, command peak and saturation per "
        "controller and factor level.")
    section.tables.append(("Sweep summary", pd.DataFrame(sweep["table"])))
    section.figures.extend((Path(p).stem, _read_png(p)) for p in sweep["plots"])
    return section


def _pareto_section(pareto: dict) -> Section:
    section = Section("Attenuation against electrical power (effort weight, Dask)")
    if not pareto.get("run"):
        section.paragraphs.append(f"The effort-weight sweep was {pareto.get('reason', 'not run')}.")
        return section
    points = pd.DataFrame(pareto["points"])
    section.paragraphs.append(
        f"{pareto['cases']} closed-loop cases of {pareto['spec']} ({pareto['failed']} failed): "
        "each controller designed with effort weights rho from 1e-4 (the unweighted design) to "
        "5 (cost E[e^2] + rho min|S_hat|^2 E[u^2]), electrical power from the drive model of "
        "design/power.py over the steady window; fronts of the raw attenuation (worst tone) "
        "and of the Wk-weighted attenuation (the seat pan's Wk r.m.s., before over after).")
    for metric in (c.split(".", 1)[1] for c in points.columns if c.startswith("dominated.")):
        beaten = points[points[f"dominated.{metric}"].astype(bool)]
        margin = points.get(f"dominated_by_db.{metric}")
        section.paragraphs.append(
            f"{metric_label(metric)}: no point is dominated by another of the same "
            "controller." if beaten.empty else
            f"{metric_label(metric)}: {len(beaten)} point(s) dominated by another of the same "
            f"controller (" + ", ".join(f"{r['controller']} rho {r['effort_weight']:g}"
                                        for _, r in beaten.iterrows())
            + (f"; by at most {margin[beaten.index].max():.2f} dB" if margin is not None
               else "") + ").")
    for share in pareto["shares"]:
        where = "power above idle" if share["power"].startswith("control") else "total power"
        head = (f"{share['controller']}, {metric_label(share['metric'])}, at "
                f"{share['fraction']:g} x the {where} of the unweighted design "
                f"({share['unweighted_power_w']:.3g} W, {share['unweighted_value']:.1f} dB)")
        section.paragraphs.append(
            f"{head}: not reached ({share['reason']})." if share["share"] is None or
            pd.isna(share["share"]) else
            f"{head}: {share['value']:.1f} dB, {100 * share['share']:.0f} % of it.")
    section.tables.append(("Cases and Pareto dominance", points))
    section.figures.extend((Path(p).stem, _read_png(p)) for p in pareto["plots"])
    return section


BOUNCE_PITCH = "rig-bounce-pitch"


def _bounce_pitch_section(bench: dict) -> Section:
    """Heave and pitch of the pan centre per target: the 2x2 FXLMS (off-line and on-line S_hat)
    against the single-channel FXLMS driving both actuators alike."""
    section = Section("Bounce and pitch with both actuators (multichannel)")
    records = [r for r in bench["records"] if r["scenario"] == BOUNCE_PITCH]
    if not records:
        section.paragraphs.append(f"{BOUNCE_PITCH} was not run (a --quick run skips it).")
        return section
    section.paragraphs.append(
        "rig-twin-pitch (validated twin, the pan in heave and pitch, front and rear actuators, "
        "the table in heave and pitch): attenuation of the pan centre's heave and pitch at each "
        "target (lock-in and the thesis's spectral-peak measure). Judged: the 2x2 FXLMS >= 20 dB "
        "in heave and pitch at every target, the on-line 2x2 >= 15 dB, and the ganged "
        "single-channel FXLMS leaving the pitch within 3 dB of uncontrolled; lqg-mc is the "
        "multichannel LQG baseline.")
    rows = []
    for r in records:
        for dof in ("seat_pan_heave", "seat_pan_pitch"):
            for f, value in r["attenuation_db"][dof].items():
                if r["ganged"]:
                    need = "pitch within 3 dB" if dof.endswith("pitch") else "-"
                    holds = abs(value) <= 3.0 if dof.endswith("pitch") else None
                else:
                    bound = {"fxlms-mc": 20.0, "fxlms-mc-online": 15.0}.get(r["controller"])
                    need = "-" if bound is None else f">= {bound:g} dB"
                    holds = None if bound is None else value >= bound
                rows.append({"controller": r["controller"] + (" (ganged)" if r["ganged"] else ""),
                             "dof": dof.removeprefix("seat_pan_"), "target Hz": f,
                             "attenuation dB": round(value, 1) or 0.0,   # no "-0"
                             "peak drop dB": round(r["attenuation_peak_db"][dof][f], 1) or 0.0,
                             "judged": need,
                             "holds": "-" if holds is None else ("yes" if holds else "NO")})
    section.tables.append(("Heave and pitch per target", pd.DataFrame(rows)))
    return section


def _comfort_section(comfort: dict) -> Section:
    """Wk-weighted against raw-error designs on the road, read at equal command power."""
    section = Section("Comfort-weighted against raw-error designs (ISO 2631-1 Wk, road)")
    if not comfort.get("run"):
        section.paragraphs.append(f"The comparison was {comfort.get('reason', 'not run')}.")
        return section
    section.paragraphs.append(
        f"{comfort['scenario']} (ISO 8608 road through a quarter-car truck, validated twin): "
        "each controller designed on the raw error and with the Wk weighting over a grid of "
        "its effort option; the weighted design's front (Wk r.m.s. against command mean "
        "square) is read at the raw default design's command. Gain = 20 log10(raw / weighted "
        "Wk r.m.s.), positive = the weighted design is more comfortable at no more command.")
    rows = []
    for c in comfort["comparisons"]:
        raw = c["raw_default"]
        rows.append({
            "controller": c["controller"], "effort option": c["option"],
            "raw Wk r.m.s. m/s^2": round(raw["wk_rms_after_m_s2"], 4),
            "raw VDV m/s^1.75": round(raw["vdv_after_m_s1_75"], 3),
            f"raw command r.m.s. {c['command_unit']}": round(raw["command_rms"], 4),
            "gain at equal command dB": c["comfort_gain_at_equal_command_db"],
            "gain at equal electrical power dB": c["comfort_gain_at_equal_electrical_power_db"],
            "least / largest gain on the raw front dB":
                f"{_fmt_db(c['least_gain_on_raw_front_db'])} / "
                f"{_fmt_db(c['largest_gain_on_raw_front_db'])}"})
    section.tables.append(("Comfort gain at equal command power", pd.DataFrame(rows)))
    points = [{"controller": c["controller"], "design": key, "option": c["option"],
               "value": point[c["option"]],
               "Wk r.m.s. m/s^2": round(point["wk_rms_after_m_s2"], 4),
               "VDV m/s^1.75": round(point["vdv_after_m_s1_75"], 3),
               "command r.m.s.": round(point["command_rms"], 4),
               "electrical power W": point["electrical_power_mean_w"]}
              for c in comfort["comparisons"] for key in ("raw", "weighted")
              for point in c["points"][key]]
    section.tables.append(("Every design of the comparison", pd.DataFrame(points)))
    return section


def _fmt_db(value) -> str:
    return "-" if value is None else f"{value:.1f} dB"


def headline_findings(results: dict) -> pd.DataFrame:
    """The thesis's headline results beside this run's, each with the criterion it is judged
    by and whether it appears (``yes``, ``NO``, or ``not run`` in a quick run)."""
    records = {(r["scenario"], r["controller"]): r for r in results["benchmark"]["records"]}
    sp1, harmonics = "rig-single-6hz-sp1", "rig-harmonics-4-6-8-12"
    rows = []

    def add(result, thesis, criterion, ours, holds):
        """``ours`` and ``holds`` are callables of the records, run only if those exist."""
        try:
            text, verdict = ours(), ("yes" if holds() else "NO")
        except KeyError:
            text, verdict = "not run", "not run"
        rows.append((result, thesis, text, criterion, verdict))

    def tone(scenario, controller, frequency, sensor=None):
        record = records[(scenario, controller)]
        return record["attenuation_db"][sensor or record["error_sensor"]][frequency]

    def at_least(result, thesis, bound, scenario, controller, frequency, sensor=None):
        add(result, thesis, f">= {bound:g} dB",
            lambda: _fmt_db(tone(scenario, controller, frequency, sensor)),
            lambda: tone(scenario, controller, frequency, sensor) >= bound)

    at_least("6 Hz, seat pan, fxlms (off-line S_hat)", "about 30 dB", 30, sp1, "fxlms", "6")
    at_least("6 Hz, seat pan, fxlms-online", "about 20 dB", 20, sp1, "fxlms-online", "6")
    at_least("6 Hz, pelvis, fxlms", "more than 15 dB", 15, sp1, "fxlms", "6", "pelvis")
    at_least("6 Hz, shoulder, fxlms", "more than 15 dB", 15, sp1, "fxlms", "6", "shoulder")
    for f in ("4", "6", "8", "12"):
        at_least(f"4/6/8/12 Hz: {f} Hz tone, fxlms", "over 20 dB", 20, harmonics, "fxlms", f)
    for f, thesis, bound in (("4", "about 20 dB", 20), ("6", "about 20 dB", 20),
                             ("8", "about 20 dB", 20), ("12", "about 5 dB", 5)):
        at_least(f"4/6/8/12 Hz: {f} Hz tone, fxlms-online", thesis, bound, harmonics,
                 "fxlms-online", f)

    def settling():
        return [seg["adaptation_s"]
                for seg in records[("rig-switching-sp1", "fxlms")]["segments"]]

    add("switching 3/6/9 -> 4/8/12 -> 5/10/15 Hz: (re-)adaptation time per segment "
        "(first within 3 dB of final), fxlms",
        "about 8 s", "every segment <= 8 s",
        lambda: ", ".join("-" if t is None else f"{t:.1f} s" for t in settling()),
        lambda: all(t is not None and t <= 8.0 for t in settling()))
    add("FF+PI, single 6 Hz tone", "good cancellation, up to about 70 % reduction", "> 3 dB",
        lambda: f"{100 * (1 - 10 ** (-tone(sp1, 'ffpi', '6') / 20)):.0f} % "
                f"({tone(sp1, 'ffpi', '6'):.1f} dB)",
        lambda: tone(sp1, "ffpi", "6") > 3.0)

    def ffpi_tones():
        return records[(harmonics, "ffpi")]["attenuation_db"]["seat_pan"]

    add("FF+PI, multiple harmonics", "no substantial reduction (2-10 Hz, five harmonics)",
        "at most one tone reduced by > 6 dB",
        lambda: " ".join(f"{f} Hz {v:.1f} dB" for f, v in ffpi_tones().items()),
        lambda: sum(v > 6.0 for v in ffpi_tones().values()) <= 1)

    def saturated(controller):
        return records[("rig-lowfreq-1hz", controller)]["saturated_fraction"]

    for controller, thesis, criterion, holds in (
            ("ffpi", "saturates", "saturated fraction > 1 %", lambda x: x > 0.01),
            ("fxlms", "no saturation", "saturated fraction < 1 %", lambda x: x < 0.01)):
        add(f"6 Hz + 0.09 g 1 Hz disturbance, {controller}", thesis, criterion,
            lambda c=controller: f"saturated {saturated(c):.3f}",
            lambda c=controller, h=holds: h(saturated(c)))
    add("LQG: good at its design point, loses it when the occupant changes (55 -> 85 kg)",
        "(this workbench's robustness criterion; not in the thesis)", "loses > 6 dB at 6 Hz",
        lambda: f"{_fmt_db(tone(sp1, 'lqg', '6'))} -> "
                f"{_fmt_db(tone('rig-mass-change', 'lqg', '6'))}",
        lambda: tone(sp1, "lqg", "6") - tone("rig-mass-change", "lqg", "6") > 6.0)
    at_least("fxlms-online keeps its attenuation when the occupant changes (55 -> 85 kg)",
             "(this workbench's robustness criterion)", 15, "rig-mass-change", "fxlms-online", "6")
    fits = results["fitting"]["fits"]
    add("vertical 5-DOF model, mean GOF over the six curves", "84.6 % (averaged per-function fits)",
        ">= 90 % (joint fit)",
        lambda: f"{100 * fits['gan2015-vertical-joint']['mean_gof']:.1f} % (joint fit)",
        lambda: fits["gan2015-vertical-joint"]["mean_gof"] >= 0.90)
    return pd.DataFrame(rows, columns=["result", "thesis", "this run", "criterion", "appears"])


def _headline_section(results: dict) -> Section:
    section = Section("The thesis's headline numbers beside ours")
    section.paragraphs.append(
        "Thesis values are from the rig with the 55 kg dummy (chapters 6 and 8); ours from the "
        "validated rig twin (rig-twin, realism = \"validated\": table wander and distortion, "
        "guide friction and backlash, the drive in volts, thesis-level on-line identification "
        "noise; one parameter calibrated on thesis 8.2.1, see `activeseat calibrate "
        "--validate` for the held-out validation table) in this run; numbers are lock-in tone "
        "attenuations (the records also hold the thesis's spectral-peak measure, "
        "attenuation_peak_db). 'appears' applies the stated criterion to this run's number: "
        "where a finding does not appear, the table says NO; nothing is tuned to make it "
        "appear. The ideal twin (realism = \"ideal\") gives the linear limit instead.")
    section.tables.append(("Headline results", headline_findings(results)))
    return section


def _band(band) -> str:
    lo, hi = band
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


def _validation_section(validation: dict) -> Section:
    section = Section("Validation of the rig twin (calibrated on one result, held-out rows)")
    if "skipped" in validation:
        section.paragraphs.append(f"Validation table: {validation['skipped']}.")
        return section
    n_held = sum(r["held_out"] for r in validation["rows"])
    n_in = sum(r["within"] for r in validation["rows"] if r["held_out"])
    section.paragraphs.append(
        f"The validated twin with its calibrated value(s) frozen, against the thesis's results "
        f"(seed {', '.join(str(s) for s in validation['seeds'])}; {validation['wall_s']} s): "
        f"{n_in} of {n_held} held-out results within their band. A row OUT is a miss of the "
        "twin; its cause is discussed in the README (section on the two twins). The same "
        "table: `activeseat calibrate --validate [--json]`.")
    calibrated = ", ".join(f"{k} = {v:g}" for k, v in validation["calibrated"].items())
    table = pd.DataFrame(
        [(r["result"], r["thesis"], r["twin"], _band(r["band"]),
          r["unit"], "yes" if r["held_out"] else "no", "in" if r["within"] else "OUT")
         for r in validation["rows"]],
        columns=["result", "thesis", "twin", "band", "unit", "held out", "within"])
    section.tables.append((f"Validation table (calibrated: {calibrated})", table))
    return section


def report_sections(results: dict) -> list[Section]:
    """The report's sections, built only from the results of one ``activeseat run``."""
    overview = Section("This run")
    overview.paragraphs.append(
        f"{'Quick' if results['quick'] else 'Full'} run in {results['wall_s']} s. Every number "
        "and figure below was computed by this run; the thesis's values are quoted beside ours.")
    return [
        overview,
        _headline_section(results),
        _fitting_section(results["fitting"]),
        _identification_section(results["identification"]),
        _design_section(results["design"]),
        _prediction_section(results["design"]),
        _benchmark_section(results["benchmark"]),
        _bounce_pitch_section(results["benchmark"]),
        _comfort_section(results["comfort"]),
        _reproduction_section(results["reproduction"]),
        _sweep_section(results["sweep"]),
        _pareto_section(results["pareto"]),
        _validation_section(results["validation"]),
    ]
