#!/usr/bin/env python3
"""Measure the navigation goals (issue 25) on the pure core and print them against their bounds.

  navigation_goals.py                 # 5 seeds of the lawnmower per controller, and the fault scenarios
  navigation_goals.py --seeds 10 --json nav.json

The lawnmower (four 200 m legs at 15 m, DVL + IMU + pressure, the start known to 1 m) flown on
the estimate with each controller and each seed (the sensors' and the start's draws), and the
truth-fed lawnmower for the cross-track comparison; then the DVL dropout, the pressure outliers,
the gyro bias step and the surfacing. Exit 1 when a goal is missed, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from _common import ArgumentParser, number, output_file_problem, process_pool  # noqa: E402

FAULTS = ("nav_dvl_dropout", "nav_pressure_outliers", "nav_gyro_bias_step", "nav_surfacing", "nav_water_track")
#: nav_water_track's loss of bottom lock [s], and how long after it the error is still watched.
WATER_TRACK_LOSS_S, WATER_TRACK_WATCH_S = (200.0, 260.0), 10.0


def _line_rms(out: dict, key: str, guidance: dict) -> float:
    """RMS of ``setpoint[key]`` on the straight legs, 20 s after each leg began."""
    import numpy as np

    from infante_control.guidance.core import build_guidance

    path = build_guidance(guidance).path
    sp = out["setpoint"]
    leg = sp["path_leg"].astype(int)
    on_line = np.array([path.segments[k][0] == "line" for k in leg])
    changed = np.concatenate([[False], np.diff(leg) != 0])
    start = np.maximum.accumulate(np.where(changed, sp["t"], sp["t"][0]))
    keep = on_line & (sp["t"] - start >= 20.0)
    return float(np.sqrt(np.mean(sp[key][keep] ** 2)))


#: The calibration's one named case (issue 45): the DVL misaligned by 0.5 deg on each axis, its scale 0.3 % off.
FIXED_CASE = {"scale_factor": 0.003, "misalignment_roll": math.radians(0.5), "misalignment_pitch": math.radians(0.5),
              "misalignment_yaw": math.radians(0.5)}
#: The calibration scenario's variants: the unit drawn from its spreads with and without the filter's
#: calibration states, and the named case (its lever arm the file's, none).
CALIBRATION_VARIANTS = ("calibrated", "uncalibrated", "fixed", "pressure")
#: The pressure depth's named case: a 0.01 % full-scale offset (700 Pa of 7 MPa) and a 0.3 % density error.
PRESSURE_CASE = {"bias_pa": 700.0, "density_error": 0.003 * 1025.0}
CALIBRATION_CONTROLLER = "gs"


def _calibration_scenario(scenario, variant: str):
    """``nav_calibration`` as the variant flies it."""
    sensors = dict(scenario.sensors)
    if variant == "uncalibrated":
        sensors["calibration_states"] = False
    elif variant == "fixed":
        sensors.update(dispersed_errors=False, dvl_errors=dict(FIXED_CASE))
    elif variant == "pressure":
        sensors.update(dispersed_errors=False, pressure_errors=dict(PRESSURE_CASE))
    return dataclasses.replace(scenario, sensors=sensors)


def _calibration_figures(out: dict, scenario) -> dict:
    """What a calibration run shows: the straight legs' drift under water, the filter's DVL calibration
    against the unit's, the NEES series (for the average over runs)."""
    import numpy as np
    from infante_nav.consistency import straight_leg_drift

    from infante_control.guidance.core import build_guidance

    est, nav = out["estimate"], out["navigation"]
    legs = straight_leg_drift(build_guidance(scenario.guidance).path.segments, out["setpoint"]["path_leg"],
                              {"x": est["true_x"], "y": est["true_y"]}, est)
    final = {k: float(est[k][-1]) for k in ("dvl_scale_factor", "dvl_misalignment_roll", "dvl_misalignment_pitch",
                                            "dvl_misalignment_yaw", "ahrs_heading_bias")}
    true_relative = nav["true_dvl_misalignment_yaw"] - nav["true_ahrs_heading_bias"]
    estimated_relative = final["dvl_misalignment_yaw"] - final["ahrs_heading_bias"]
    return {
        "legs": legs,
        "scale_error_pct": 100.0 * abs(final["dvl_scale_factor"] - nav["true_dvl_scale_factor"]),
        "scale_sigma_pct": 100.0 * float(est["sigma_dvl_scale_factor"][-1]),
        **{f"{axis}_error_deg": math.degrees(abs(final[f"dvl_misalignment_{axis}"]
                                                 - nav[f"true_dvl_misalignment_{axis}"]))
           for axis in ("roll", "pitch", "yaw")},
        **{f"{axis}_sigma_deg": math.degrees(float(est[f"sigma_dvl_misalignment_{axis}"][-1]))
           for axis in ("roll", "pitch", "yaw")},
        "yaw_to_heading_reference_error_deg": math.degrees(abs(estimated_relative - true_relative)),
        "heading_bias_sigma_deg": math.degrees(float(est["sigma_ahrs_heading_bias"][-1])),
        **{f"outside_3sigma_{axis}": float(np.mean(np.abs(est[axis] - est[f"true_{axis}"]) > 3 * est[f"sigma_{axis}"]))
           for axis in ("x", "y", "z")},
        "depth_error_rms_m": float(np.sqrt(np.mean((est["z"] - est["true_z"]) ** 2))),
        "depth_error_max_m": float(np.max(np.abs(est["z"] - est["true_z"]))),
        "depth_sigma_end_m": float(est["sigma_z"][-1]),
        "survey_depth_m": float(np.median(est["true_z"][est["t"] > est["t"][-1] - 300.0])),
        "nees_series": np.asarray(est["nees"]).tolist(),
    }


def one(job: tuple) -> dict:
    """One run: (scenario, controller, seed[, variant]) -> its figures."""
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    name, controller, seed, *rest = job
    variant = rest[0] if rest else ""
    scenario = dataclasses.replace(load_scenario(name), seed=seed)
    if name == "nav_calibration":
        scenario = _calibration_scenario(scenario, variant)
    start = time.perf_counter()
    out = run_scenario_core(scenario, controller)
    row = {"scenario": name, "controller": controller, "seed": seed, "wall_s": time.perf_counter() - start}
    if name == "nav_calibration":
        row["variant"] = variant
        row.update(_calibration_figures(out, scenario))
        row.update({k: v for k, v in out["navigation"].items() if k.startswith(("nees", "true_", "outside"))})
        return row
    if name in ("nav_lawnmower", "lawnmower"):
        key = "true_cross_track_m" if name == "nav_lawnmower" else "cross_track_error_m"
        row["true_cross_track_lines_rms_m"] = _line_rms(out, key, scenario.guidance)
        if name == "nav_lawnmower":
            sp = out["setpoint"]
            sp["navigation_cross_error_m"] = sp["true_cross_track_m"] - sp["cross_track_error_m"]
            row["navigation_cross_error_lines_rms_m"] = _line_rms(out, "navigation_cross_error_m", scenario.guidance)
    if "navigation" in out:
        row.update(out["navigation"])
        est = out["estimate"]
        if name == "nav_lawnmower":
            row["nees_series"] = est["nees"].tolist()
        if name == "nav_dvl_dropout":
            import numpy as np

            w = (est["t"] >= 60.0) & (est["t"] <= 125.0)
            outside = ((np.abs(est["x"] - est["true_x"]) > 3 * est["sigma_x"])
                       | (np.abs(est["y"] - est["true_y"]) > 3 * est["sigma_y"]))
            row["dropout_outside_3sigma"] = int(np.sum(outside[w]))
            row["depth_held_max_m"] = float(np.max(np.abs(out["odometry"]["z"] - 15.0)))
        if name == "nav_water_track":
            import numpy as np

            a, b = WATER_TRACK_LOSS_S
            w = (est["t"] >= a) & (est["t"] <= b + WATER_TRACK_WATCH_S)
            outside = ((np.abs(est["x"] - est["true_x"]) > 3 * est["sigma_x"])
                       | (np.abs(est["y"] - est["true_y"]) > 3 * est["sigma_y"]))
            row["water_track_outside_3sigma"] = int(np.sum(outside[w]))
            odo = out["odometry"]
            for axis in ("u", "v"):
                truth = np.interp(est["t"], odo["t"], odo[axis])
                row[f"water_track_{axis}_error_rms_mps"] = float(np.sqrt(np.mean((est[axis] - truth)[w] ** 2)))
            row["current_error_mps"] = float(np.hypot(est["current_north"][w] - est["true_current_north"][w],
                                                      est["current_east"][w] - est["true_current_east"][w]).max())
        if name == "nav_pressure_outliers":
            import numpy as np

            burst = (est["t"] >= 59.0) & (est["t"] <= 65.0)
            row["depth_disturbance_m"] = float(np.max(np.abs(est["z"] - est["true_z"])[burst]))
    return row


def calibration_goals(runs: list[dict]) -> list[tuple]:
    """The calibration's rows (issue 45): the named case's estimates, the straight legs' drift over the
    dispersed units with the calibration states and without them, the NEES averaged over those runs."""
    from infante_nav.consistency import averaged_nees_band, cep

    fixed = next(r for r in runs if r["variant"] == "fixed")
    by = {v: [r for r in runs if r["variant"] == v] for v in ("calibrated", "uncalibrated")}
    fixed_cep50 = cep([leg["drift_pct"] for leg in fixed["legs"]])[0]
    drift = {v: cep([leg["drift_pct"] for r in rs for leg in r["legs"]]) for v, rs in by.items()}
    legs = {v: sum(len(r["legs"]) for r in rs) for v, rs in by.items()}

    def band_share(rs):
        series = [r.pop("nees_series") for r in rs]
        n, length = len(series), min(len(s) for s in series)
        low, high = averaged_nees_band(n)
        average = [sum(s[k] for s in series) / n for k in range(length)]
        return sum(low <= a <= high for a in average) / length, low, high, sum(average) / length

    shares = {v: band_share(rs) for v, rs in by.items()}
    fixed.pop("nees_series", None)
    pressure = next(r for r in runs if r["variant"] == "pressure")
    pressure.pop("nees_series", None)
    rho_g = 1025.0 * 9.81
    bias_m = PRESSURE_CASE["bias_pa"] / rho_g
    density_m = PRESSURE_CASE["density_error"] / 1025.0 * pressure["survey_depth_m"]
    pooled = {a: sum(r[f"outside_3sigma_{a}"] for r in by["calibrated"]) / len(by["calibrated"])
              for a in ("x", "y", "z")}  # equal sample counts per run
    share, low, high, mean = shares["calibrated"]
    u_share, _, _, u_mean = shares["uncalibrated"]
    n = len(by["calibrated"])
    return [
        ("calibration, the named case (0.5 deg on each axis, 0.3 %): scale-factor error [%] after the 465 s leg "
         f"(sigma {fixed['scale_sigma_pct']:.3f} %)", fixed["scale_error_pct"], "<= 0.03",
         fixed["scale_error_pct"] <= 0.03),
        ("calibration, the named case: pitch misalignment error [deg] (sigma "
         f"{fixed['pitch_sigma_deg']:.3f})", fixed["pitch_error_deg"], "<= 0.05", fixed["pitch_error_deg"] <= 0.05),
        ("calibration, the named case: yaw misalignment to the heading reference (the DVL's yaw less the AHRS "
         "heading's bias, what a position fix can see) error [deg]", fixed["yaw_to_heading_reference_error_deg"],
         "<= 0.05", fixed["yaw_to_heading_reference_error_deg"] <= 0.05),
        ("calibration, the named case: yaw misalignment to the IMU's axes error [deg] (no position fix tells it "
         "from the AHRS heading's own bias: bounded by that bias's sigma, "
         f"{fixed['heading_bias_sigma_deg']:.3f} deg after the leg)", fixed["yaw_error_deg"], "<= 0.05",
         fixed["yaw_error_deg"] <= 0.05),
        ("calibration, the named case: roll misalignment error [deg] (it mixes sway and heave, both near zero on "
         f"a level leg: weakly observable and without effect on level drift; sigma {fixed['roll_sigma_deg']:.3f})",
         fixed["roll_error_deg"], "<= 0.05", fixed["roll_error_deg"] <= 0.05),
        (f"calibration, the named case: drift on the {len(fixed['legs'])} dead-reckoned straight legs (no fix "
         "fused over the leg), CEP50 [% of distance]", fixed_cep50, "<= 0.2", fixed_cep50 <= 0.2),
        (f"{n} dispersed units, calibration states: drift on the dead-reckoned straight legs ({legs['calibrated']} "
         f"legs), CEP50 [% of distance] (without the states: {drift['uncalibrated'][0]:.3f} over "
         f"{legs['uncalibrated']} legs)",
         drift["calibrated"][0], "<= 0.2", drift["calibrated"][0] <= 0.2),
        (f"{n} dispersed units, calibration states: the same, CEP95 [% of distance] (without the states: "
         f"{drift['uncalibrated'][1]:.3f})", drift["calibrated"][1], "<= 0.5", drift["calibrated"][1] <= 0.5),
        ("pressure depth, 0.01 % FS offset and 0.3 % density error: the budget is "
         f"{bias_m:.3f} m (offset) + {density_m:.3f} m (density at {pressure['survey_depth_m']:.0f} m) = "
         f"{bias_m + density_m:.3f} m (RSS {math.hypot(bias_m, density_m):.3f}); the estimate's depth error RMS "
         f"{pressure['depth_error_rms_m']:.3f} m, max {pressure['depth_error_max_m']:.3f} m, its sigma "
         f"{pressure['depth_sigma_end_m']:.3f} m at the end; the depth's samples outside 3 sigma (this run's N "
         f"{pressure['outside_3sigma_x']:.4f}, E {pressure['outside_3sigma_y']:.4f}; over the {n} dispersed units, "
         f"pooled: N {pooled['x']:.4f}, E {pooled['y']:.4f}, D {pooled['z']:.4f}, a unit's constant errors making "
         f"a whole run's samples one draw)", pressure["outside_3sigma_z"], "<= 0.0027",
         pressure["outside_3sigma_z"] <= 0.0027),
        (f"{n} dispersed units: NEES averaged over the runs inside its 95 % band [{low:.2f}, {high:.2f}] "
         f"(Bar-Shalom), share of instants; mean {mean:.2f} (without the calibration states: share "
         f"{u_share:.3f}, mean {u_mean:.1f})", share, ">= 0.90", share >= 0.90),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=number(1, 1000, integer=True), default=5,
                        help="lawnmower seeds per controller (default 5)")
    parser.add_argument("--calibration-runs", type=number(0, 1000, integer=True), default=40,
                        help="dispersed DVL units flown through the calibration leg and the survey, with the "
                             "filter's calibration states and without them (default 40; 0: none)")
    parser.add_argument("--workers", type=number(1, 64, integer=True), default=2)
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/navigation.md")
    args = parser.parse_args(argv)
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:  # before the minutes of runs, not after them
        print(f"navigation_goals.py: {problem}", file=sys.stderr)
        return 2
    jobs = [("nav_lawnmower", c, s) for c in ("mpc", "gs") for s in range(args.seeds)]
    jobs += [("lawnmower", c, 0) for c in ("mpc", "gs")] + [(f, "mpc", 0) for f in FAULTS]
    if args.calibration_runs:
        jobs += [("nav_calibration", CALIBRATION_CONTROLLER, 0, "fixed"),
                 ("nav_calibration", CALIBRATION_CONTROLLER, 0, "pressure")]
        jobs += [("nav_calibration", CALIBRATION_CONTROLLER, s, v) for v in ("calibrated", "uncalibrated")
                 for s in range(args.calibration_runs)]
    start = time.perf_counter()
    with process_pool(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    wall = time.perf_counter() - start
    lawn = [r for r in rows if r["scenario"] == "nav_lawnmower"]
    truth = {r["controller"]: r["true_cross_track_lines_rms_m"] for r in rows if r["scenario"] == "lawnmower"}
    fault = {r["scenario"]: r for r in rows if r["scenario"] in FAULTS}

    def worst(key, fn=max):
        return fn(r[key] for r in lawn)

    # one run's NEES carries its run-constant draws (the start's error, the AHRS heading bias): a 2.9 sigma
    # start keeps a whole run above the band; the band is a statement about the samples of many runs
    pooled_nees = sum(r["nees_in_band_fraction"] for r in lawn) / len(lawn)  # equal sample counts per run
    # Bar-Shalom's test over the Monte Carlo runs: at each instant the NEES averaged over N runs, times N, is
    # chi-square with 7 N degrees of freedom when the filter is consistent (its run-constant draws included)
    from scipy.stats import chi2

    band_rows = []
    for controller in ("mpc", "gs"):
        series = [r.pop("nees_series") for r in lawn if r["controller"] == controller]
        n = len(series)
        length = min(len(s) for s in series)
        average = [sum(s[k] for s in series) / n for k in range(length)]
        low, high = chi2.ppf(0.025, 7 * n) / n, chi2.ppf(0.975, 7 * n) / n
        band_rows.append((controller, n, sum(low <= a <= high for a in average) / length, low, high))
    average_nees = min(f for _, _, f, _, _ in band_rows)
    cross_ok = all(r["true_cross_track_lines_rms_m"] <= 2 * truth[r["controller"]]
                   + r["navigation_cross_error_lines_rms_m"] for r in lawn)
    goals = [
        ("lawnmower drift at the end [% of distance], worst", worst("drift_final_pct"), "<= 0.5",
         worst("drift_final_pct") <= 0.5),
        ("lawnmower largest drift after 100 m [%], worst", worst("drift_max_pct"), "<= 0.5",
         worst("drift_max_pct") <= 0.5),
        ("depth error RMS [m], worst", worst("depth_error_rms_m"), "<= 0.05", worst("depth_error_rms_m") <= 0.05),
        ("heading error RMS [deg], worst", worst("heading_error_rms_deg"), "<= 0.5",
         worst("heading_error_rms_deg") <= 0.5),
        (f"NEES inside its 95 % band, all runs' samples pooled (worst run {worst('nees_in_band_fraction', min):.3f}; "
         f"mean NEES {sum(r['nees_mean'] for r in lawn) / len(lawn):.2f}, 7 if consistent)", pooled_nees, ">= 0.90",
         pooled_nees >= 0.9),
        (f"NEES averaged over the {band_rows[0][1]} runs inside its 95 % band [{band_rows[0][3]:.2f}, "
         f"{band_rows[0][4]:.2f}] (Bar-Shalom), share of instants, worse controller", average_nees,
         "(reported)", True),
        ("true cross-track on the legs [m], worst (truth-fed: "
         f"mpc {truth['mpc']:.4f}, gs {truth['gs']:.4f})", worst("true_cross_track_lines_rms_m"),
         "<= 2 x truth-fed + navigation error", cross_ok),
        ("60 s DVL dropout: samples outside 3 sigma", fault["nav_dvl_dropout"]["dropout_outside_3sigma"], "0",
         fault["nav_dvl_dropout"]["dropout_outside_3sigma"] == 0),
        ("60 s DVL dropout: depth held [m]", fault["nav_dvl_dropout"]["depth_held_max_m"], "<= 0.2",
         fault["nav_dvl_dropout"]["depth_held_max_m"] <= 0.2),
        ("pressure outliers rejected (of 10)", fault["nav_pressure_outliers"]["pressure_rejected"], "10",
         fault["nav_pressure_outliers"]["pressure_rejected"] == 10),
        ("pressure outliers: depth estimate disturbed [m]", fault["nav_pressure_outliers"]["depth_disturbance_m"],
         "< 0.05", fault["nav_pressure_outliers"]["depth_disturbance_m"] < 0.05),
        ("gyro bias step: heading error RMS [deg]", fault["nav_gyro_bias_step"]["heading_error_rms_deg"], "<= 0.5",
         fault["nav_gyro_bias_step"]["heading_error_rms_deg"] <= 0.5),
        ("bottom lock lost for 60 s in a 0.29 m/s current: samples outside 3 sigma over the loss and 10 s after "
         f"(the water track fused {fault['nav_water_track']['dvl_water_fused']} times; the velocity's error RMS over "
         f"the loss u {fault['nav_water_track']['water_track_u_error_rms_mps']:.4f}, v "
         f"{fault['nav_water_track']['water_track_v_error_rms_mps']:.4f} m/s; the current's, largest, "
         f"{fault['nav_water_track']['current_error_mps']:.4f} m/s)",
         fault["nav_water_track"]["water_track_outside_3sigma"], "0",
         fault["nav_water_track"]["water_track_outside_3sigma"] == 0),
        ("surfacing: error 5 s after the first fix [m]", fault["nav_surfacing"]["horizontal_error_after_fix_m"],
         f"<= {math.sqrt(5.991) * 2.5:.2f} (the fix's 95 % radius)",
         fault["nav_surfacing"]["horizontal_error_after_fix_m"] <= math.sqrt(5.991) * 2.5),
    ]
    if args.calibration_runs:
        goals += calibration_goals([r for r in rows if r["scenario"] == "nav_calibration"])
    print(f"navigation goals: {len(rows)} runs on the pure core in {wall:.0f} s ({args.workers} workers)")
    for label, value, bound, met in goals:
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {'met   ' if met else 'MISSED'} {label}: {shown} (goal {bound})")
    if args.json:
        args.json.write_text(json.dumps({"runs": rows, "goals": [
            {"goal": g[0], "value": g[1], "bound": g[2], "met": g[3]} for g in goals]}, indent=1, default=float))
    if args.docs:
        from _results import goals_table, write_results

        body = (f"{len(rows)} runs on the pure core ({args.seeds} lawnmower seeds per controller, the truth-fed "
                "lawnmower, the five fault scenarios; the calibration's named case and "
                f"{args.calibration_runs} dispersed DVL units with and without the filter's calibration states, "
                f"`nav_calibration` flown by the {CALIBRATION_CONTROLLER} controller), the worst of the runs where "
                "a goal is per run.\n\n"
                + goals_table(goals))
        command = f"scripts/navigation_goals.py --seeds {args.seeds} --docs"
        print(f"wrote {write_results('navigation.md', 'Navigation goals', command, body)}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
