#!/usr/bin/env python3
"""The calibration figures of data/rig/README.md, re-run through the CLI on data/rig/default.json.

(a) Chirp identification: `vsds chirp --rig sim` in both DOFs, the default 1-100 Hz log sweep and
    the source's narrow 2-5 Hz sweep (the rig file's chirp amplitudes); the CLI's fit of the
    true drive model (with the I/O delay) from the log's header, and tests/sim/check_chirp_fit.py's
    independent order-2 output-error fit (SciPy): fit, poles and DC gain against the drive model,
    for seed 1, and the pole error's spread over the noise draws of seeds 1-SEEDS (the 2-5 Hz
    sweep's pole error depends on the draw).
(c) The rig's inertia and friction felt: along the ideal-spring LCO (`vsds flutter --simulate 40
    --trajectory`, 1 kHz, last quarter as tests/analysis/lco_test.cc) the RMS of the extra force
    m_r q'' + F_f(q') an uncompensated rig adds, relative to the RMS virtual-spring force, computed
    here from the trajectory (q'' by central differences, F_f from the rig file's friction law);
    the linear flutter boundary with the rig's inertia felt (`vsds flutter --uncompensated`), with
    the pitch inertia alone (the rig file with the plunge moving inertia set to 0), and the
    nonlinear 60 s simulation with inertia and friction felt (`--uncompensated --simulate 60`).
Writes reports/bench/rig_calibration.json, and from it rig_calibration.md (a) and
rig_calibration.inertia.md (c) (data/rig/README.md embeds them). Takes a few seconds.

    python3 tests/bench/rig_calibration.py --build-dir build [--render]
"""
import argparse
import datetime
import json
import math
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fidelity_robustness import Cli  # noqa: E402
from make_tables import git_commit  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RIG = os.path.join(ROOT, "data", "rig", "default.json")
CHECK_FIT = os.path.join(ROOT, "tests", "sim", "check_chirp_fit.py")
DOFS = ("plunge", "pitch")
CASES = ("case1", "case2")
# (dof, f0, f1) of the chirp table: the default sweep, then the source's narrow one.
CHIRPS = (("plunge", 1, 100), ("pitch", 1, 100), ("plunge", 2, 5), ("pitch", 2, 5))
LCO_SECONDS, DECAY_SECONDS = 40, 60
# check_chirp_fit.py prints the damping ratio -Re(p)/|p| of one identified pole to 4 decimals: a
# pair of real poles reads 1.0000 (an underdamped pair below 0.99995 cannot round to it).
REAL_POLES_DAMPING = 0.99995
# Noise draws per chirp row: 5 shows whether a pole error is the log's or the draw's at ~1 s each.
SEEDS = 5


def chirp_row(cli, work, dof, f0, f1):
    """Seed 1's figures, and "seeds": the pole figures of seeds 1..SEEDS."""
    rows = [chirp_draw(cli, work, dof, f0, f1, seed) for seed in range(1, SEEDS + 1)]
    row = dict(rows[0])
    row["seeds"] = [{k: r[k] for k in ("seed", "pole_magnitude_error_percent",
                                       "damping_identified")} for r in rows]
    return row


def chirp_draw(cli, work, dof, f0, f1, seed):
    log = f"{work}/chirp_{dof}_{f0}_{f1}_{seed}.csv"
    cli("chirp", "--rig", "sim", "--dof", dof, "--f0", f0, "--f1", f1, "--seed", seed, "--out", log)
    meta = dict(line[1:].split(":", 1) for line in open(log)
                if line.startswith("#") and ":" in line)
    meta = {k.strip(): v.strip() for k, v in meta.items()}
    r = subprocess.run([sys.executable, CHECK_FIT, log, dof], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"check_chirp_fit.py {log}: {r.stderr.strip()}")

    def number(pattern):
        m = re.search(pattern, r.stdout)
        if not m:
            raise RuntimeError(f"check_chirp_fit.py output lacks /{pattern}/:\n{r.stdout}")
        return float(m.group(1))
    return {"seed": seed, "dof": dof, "f0_hz": f0, "f1_hz": f1,
            "amplitude_v": float(meta["amplitude_v"]),
            "duration_s": float(meta["duration_s"]), "rate_hz": float(meta["rate_hz"]),
            "true_model_fit_percent": float(meta["true_drive_model_fit_percent"]),
            "oe_fit_percent": number(r"order-2 OE fit (\S+) %"),
            "pole_magnitude_error_percent": number(r"\|pole\| error (\S+) %"),
            "damping_identified": number(r"damping ratio id (\S+)"),
            "damping_true": number(r"damping ratio id \S+ true (\S+)"),
            "dc_gain_error_percent": number(r"DC gain identified .* error (\S+) %")}


def value(x):
    """A rig-file number: bare or {"value": x, ...}."""
    return x["value"] if isinstance(x, dict) else x


def friction(f, v):
    """F_f(v) of data/rig/README.md: (F_C + (F_S - F_C) e^{-(v/v_S)^2}) sigma(v/v_eps) + b v."""
    fc, fs = value(f["coulomb"]), value(f["breakaway"])
    s = v / value(f["smoothing_velocity"])
    return ((fc + (fs - fc) * math.exp(-(v / value(f["stribeck_velocity"])) ** 2)) *
            s / math.sqrt(1 + s * s) + value(f["viscous"]) * v)


def virtual_force(law, q, v):
    """The virtual spring-damper of a scenario: (k0 + k1 q + k2 q^2 + ...) q + c v."""
    return sum(k * q ** (i + 1) for i, k in enumerate(law["stiffness_poly"])) + law["damping"] * v


def force_shares(trajectory, scenario, rig):
    """{dof: 100 RMS(m_r q'' + F_f(q')) / RMS(F_virtual)} over the trajectory's last quarter."""
    rows = [list(map(float, line.split(","))) for line in open(trajectory)
            if line[:1].isdigit()]
    dt = rows[1][0] - rows[0][0]
    shares = {}
    for i, dof in enumerate(DOFS):
        extra2 = virtual2 = 0.0
        for k in range(len(rows) * 3 // 4, len(rows) - 1):
            q, v = rows[k][1 + i], rows[k][3 + i]
            qdd = (rows[k + 1][3 + i] - rows[k - 1][3 + i]) / (2 * dt)
            extra = value(rig[dof]["moving_inertia"]) * qdd + friction(rig[dof]["friction"], v)
            extra2 += extra ** 2
            virtual2 += virtual_force(scenario["virtual"][dof], q, v) ** 2
        shares[dof] = 100 * math.sqrt(extra2 / virtual2)
    return shares


def inertia_case(cli, work, case, pitch_only_rig):
    path = os.path.join(ROOT, "data", "scenarios", f"{case}.json")
    trajectory = f"{work}/ideal_{case}.csv"
    ideal = json.loads(cli("flutter", "--scenario", path, "--json", "--simulate", LCO_SECONDS,
                           "--trajectory", trajectory))
    felt = json.loads(cli("flutter", "--scenario", path, "--json", "--uncompensated",
                          "--simulate", DECAY_SECONDS))
    pitch_only = json.loads(cli("flutter", "--scenario", path, "--json", "--uncompensated",
                                "--rig-params", pitch_only_rig))
    scenario = json.load(open(path))
    return {"airspeed_mps": scenario["airspeed_mps"],
            "initial_alpha_rad": scenario["initial"]["alpha_rad"],
            "ideal_lco": ideal["simulation"]["lco"],
            "force_share_percent": force_shares(trajectory, scenario, json.load(open(RIG))),
            "boundary_ideal_mps": ideal["flutter_speed_mps"],
            "boundary_inertia_felt_mps": felt["flutter_speed_mps"],
            "boundary_pitch_inertia_only_mps": pitch_only["flutter_speed_mps"],
            "uncompensated_lco": felt["simulation"]["lco"],
            "uncompensated_alpha_amplitude_rad": felt["simulation"]["alpha_amplitude_rad"]}


STAMP = "<!-- generated by tests/bench/rig_calibration.py -->"


def header(data, seeds="seed 1"):
    return [STAMP, "", f"Commit {data['commit']}, {data['date']}; data/rig/default.json, {seeds}; "
            "do not edit (regenerate with `bash build.sh bench`).", ""]


def spread(r):
    """The pole error over the row's noise draws: median (min-max), and the real-pole draws."""
    draws = r["seeds"]
    errors = sorted(d["pole_magnitude_error_percent"] for d in draws
                    if d["damping_identified"] < REAL_POLES_DAMPING)
    real = len(draws) - len(errors)
    text = (f"{errors[len(errors) // 2]:.2f} % ({errors[0]:.2f}-{errors[-1]:.2f} %)"
            if errors else "-")
    return text + (f", real poles in {real} of {len(draws)}" if real else "")


def render_chirps(data):
    n = len(data["chirps"][0]["seeds"])
    lines = header(data, f"seed 1 (the last column: seeds 1-{n})") + [
        "| log | true drive model fit (C++, with delay) | order-2 OE fit (SciPy) | identified "
        f"poles vs drive model | DC gain error | \\|p\\| error over {n} noise draws: median "
        "(range) |", "|---|---|---|---|---|---|"]
    for r in data["chirps"]:
        log = (f"{r['dof']}, {r['f0_hz']}-{r['f1_hz']} Hz log sweep, {r['amplitude_v']:g} V, "
               f"{r['duration_s']:g} s at {r['rate_hz'] / 1000:g} kHz")
        if r["damping_identified"] >= REAL_POLES_DAMPING:
            poles = "two real poles: the resonance is not identifiable"
        else:
            poles = (f"\\|p\\| {r['pole_magnitude_error_percent']:.2f} %, ζ "
                     f"{r['damping_identified']:.3f} vs {r['damping_true']:.3f}")
        lines.append(f"| {log} | {r['true_model_fit_percent']:.2f} % | {r['oe_fit_percent']:.2f} % "
                     f"| {poles} | {r['dc_gain_error_percent']:+.2f} % | {spread(r)} |")
    return "\n".join(lines) + "\n"


def render_inertia(data):
    c = [data["cases"][case] for case in CASES]

    def both(fmt, key, dof=None):
        return " / ".join(fmt.format(x[key][dof] if dof else x[key]) for x in c)
    lines = header(data) + [
        f"Case 1 / case 2 (airspeeds {both('{:g}', 'airspeed_mps')} m/s).", "",
        "| quantity | case 1 / case 2 |", "|---|---|",
        f"| ideal-spring LCO ({LCO_SECONDS} s, last quarter): RMS of m_r q̈ + F_f(q̇) relative "
        f"to the RMS virtual-spring force, plunge | "
        f"{both('{:.0f} %', 'force_share_percent', 'plunge')} |",
        f"| same, pitch | {both('{:.1f} %', 'force_share_percent', 'pitch')} |",
        f"| linear flutter boundary, ideal springs | {both('{:.2f} m/s', 'boundary_ideal_mps')} |",
        f"| linear flutter boundary, the rig's inertia felt | "
        f"{both('{:.2f} m/s', 'boundary_inertia_felt_mps')} |",
        f"| same, the pitch inertia alone felt | "
        f"{both('{:.2f} m/s', 'boundary_pitch_inertia_only_mps')} |",
        f"| nonlinear, inertia and friction felt ({DECAY_SECONDS} s): LCO | "
        f"{' / '.join('yes' if x['uncompensated_lco'] else 'no' for x in c)} |",
        f"| same: α amplitude, last quarter (α₀ {both('{:g}', 'initial_alpha_rad')} rad) | "
        f"{both('{:.2g} rad', 'uncompensated_alpha_amplitude_rad')} |"]
    return "\n".join(lines) + "\n"


def write_tables(data, out):
    for path, text in ((out + ".md", render_chirps(data)),
                       (out + ".inertia.md", render_inertia(data))):
        open(path, "w").write(text)
        print(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "bench", "rig_calibration"))
    ap.add_argument("--render", action="store_true",
                    help="only write the .md again from the .json (no runs)")
    a = ap.parse_args()
    if a.render:
        write_tables(json.load(open(a.out + ".json")), a.out)
        return
    cli = Cli(a.build_dir)
    data = {"commit": git_commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    with tempfile.TemporaryDirectory(prefix="vsds_rig_calibration_") as work:
        data["chirps"] = [chirp_row(cli, work, *c) for c in CHIRPS]
        rig = json.load(open(RIG))
        rig["plunge"]["moving_inertia"] = 0.0
        pitch_only_rig = f"{work}/rig_pitch_inertia_only.json"
        json.dump(rig, open(pitch_only_rig, "w"), indent=1)
        data["cases"] = {case: inertia_case(cli, work, case, pitch_only_rig) for case in CASES}
    json.dump(data, open(a.out + ".json", "w"), indent=1)
    write_tables(data, a.out)


if __name__ == "__main__":
    main()
