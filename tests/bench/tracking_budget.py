#!/usr/bin/env python3
"""Issue 15: the tracking NRMSE budget of the demo's fidelity runs, one rig noise source at a time.

The tracking NRMSE (system.md section 7; `vsds fidelity`) is the measured force/torque against
the virtual law on the true state. The demo's fidelity runs (controller_fidelity_friction.json,
case 1 / case 2, 60 s, `vsds run --rig sim`, seeds SEEDS) are re-run on copies of
data/rig/default.json with one source removed at a time:
  - drive noise off (input_noise_v 0),
  - transducer noise and resolution off (the bias stays: the loop removes it from the measured
    force, the NRMSE's reference),
  - encoders unquantized (counts_per_rev 1e9),
  - Coulomb and Stribeck friction off (coulomb, breakaway 0; the viscous part stays),
and with all four off. Each run's log gives `vsds fidelity`'s NRMSE and its split (observer:
the law on the estimated state against the law on the true state; loop: measured against the
reference; transducer: measured against true) and, computed here from the log with numpy (an
independent check of `vsds fidelity`'s total), the total's spectrum in bands BANDS_HZ.

The force loop's disturbance sensitivity |S| = 1 / |1 + L| from 1 to 1000 Hz is computed here
from the config's discrete gains (the controller exactly as config/controller_config.h states
it, the design model z = [x; u_prev] it was synthesized on), checked against `vsds
synthesize`'s own |S| at 2 and 3 Hz and its peak (the config's "report"). The drive noise's
predicted share of the NRMSE is the integral of |P S|^2 times the noise's spectrum (the rig
file's first-order band-limited noise as the simulator draws it, P the rig's drive model
held over a period) over each band, on two plants: the design model (what synthesize sees, the
airfoil restrained as in the chirp) and the free airfoil, where above the airfoil's own modes
the drive force is shared between the rig's moving parts and the airfoil:
F_s / F_d = M s / ((M + m_r) s + b) (rig.h's chain with the airfoil's inertia M alone).
Writes reports/bench/tracking_budget.md and .json.

    /usr/bin/python3 tests/bench/tracking_budget.py --build-dir build [--work DIR] [--jobs 2]
"""
import concurrent.futures
import datetime
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import friction_compensation as fc  # noqa: E402 (bench_setup)
import tap_resolution as tr  # noqa: E402 (read_log)
import vsds_linear as vl  # noqa: E402 (run, setv, ROOT)

ROOT = vl.ROOT
CONFIG = "reports/demo/controller_fidelity_friction.json"
# The same gains without the friction feedforward: with the rig's dry friction removed, the
# feedforward would inject the steps it is meant to cancel.
CONFIG_NO_FEEDFORWARD = "reports/demo/controller_fidelity.json"
CASES = ("case1", "case2")
SEEDS = (1, 2)  # 1: the demo's
DURATION_S = 60.0
BANDS_HZ = ((0, 20), (20, 50), (50, 200), (200, 1000), (1000, 5000))
TARGET_PERCENT = 2.0  # issue 15's bound on the tracking NRMSE, both DOFs
DOFS = ("plunge", "pitch")
S_FREQS_HZ = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)


def no_drive_noise(rig):
    for d in DOFS:
        vl.setv(rig[d], "input_noise_v", 0.0)


def no_transducer_noise(rig):
    for d in DOFS:
        vl.setv(rig[d]["transducer"], "noise", 0.0)
        vl.setv(rig[d]["transducer"], "resolution", 0.0)


def unquantized_encoders(rig):
    for d in DOFS:
        vl.setv(rig[d]["encoder"], "counts_per_rev", 1e9)


def no_dry_friction(rig):
    for d in DOFS:
        vl.setv(rig[d]["friction"], "coulomb", 0.0)
        vl.setv(rig[d]["friction"], "breakaway", 0.0)


# (title, tag, rig edits, config)
SOURCES = (("drive noise off", "no_drive", (no_drive_noise,), CONFIG),
           ("transducer noise and resolution off", "no_transducer", (no_transducer_noise,),
            CONFIG),
           ("encoders unquantized", "unquantized", (unquantized_encoders,), CONFIG),
           ("Coulomb and Stribeck off, feedforward kept", "no_dry_ff", (no_dry_friction,), CONFIG),
           ("Coulomb and Stribeck off, feedforward off", "no_dry", (no_dry_friction,),
            CONFIG_NO_FEEDFORWARD))
VARIANTS = ((("default rig", "default", (), CONFIG),
             ("default rig, feedforward off", "default_no_ff", (), CONFIG_NO_FEEDFORWARD)) +
            SOURCES +
            (("all four off (feedforward off)", "all_off",
              sum((s[2] for s in SOURCES if s[1] != "no_dry_ff"), ()), CONFIG_NO_FEEDFORWARD),))


def ripple_configs(vsds, work):
    """The demo's fidelity design (reports/demo/design_fidelity_friction.json, its paths made
    absolute) with the disturbance_rejection blocks of data/designs/fidelity.json (their
    ripple_band_hz: the UIE weight raised for the 20-200 Hz ripple), synthesized with and without
    the demo's friction feedforward: {"with": path, "without": path}."""
    demo = os.path.join(ROOT, "reports/demo")
    design = json.load(open(os.path.join(demo, "design_fidelity_friction.json")))
    source = json.load(open(os.path.join(ROOT, "data/designs/fidelity.json")))
    design["disturbance_rejection"] = source["disturbance_rejection"]
    for d in DOFS:
        dd = design["dofs"][d]
        dd["model"] = os.path.join(demo, dd["model"])
        dd.pop("disturbance_rejection", None)
        if "disturbance_rejection" in source["dofs"][d]:
            dd["disturbance_rejection"] = source["dofs"][d]["disturbance_rejection"]
    design["meso"]["file"] = os.path.join(demo, design["meso"]["file"])
    design["friction_compensation"]["file"] = os.path.join(
        demo, design["friction_compensation"]["file"])
    design["restrain"]["airfoil"] = os.path.normpath(
        os.path.join(demo, design["restrain"]["airfoil"]))
    out = {}
    for tag in ("with", "without"):
        if tag == "without":
            design.pop("friction_compensation")
        dp = os.path.join(work, "design_ripple_%s.json" % tag)
        cp = os.path.join(work, "controller_ripple_%s.json" % tag)
        if not os.path.exists(cp):
            json.dump(design, open(dp, "w"), indent=1)
            vl.run([vsds, "synthesize", "--design", dp, "--out", cp])
        out[tag] = cp
    return out


def rig_file(work, tag, edits):
    rig = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    for e in edits:
        e(rig)
    rig["name"] = "default-" + tag
    path = os.path.join(work, "rig_%s.json" % tag)
    json.dump(rig, open(path, "w"), indent=1)
    return path


LOG_COLS = ("t", "law_scale", "force_n", "torque_nm", "ref_plunge_n", "ref_pitch_nm", "true_h_m",
            "true_alpha_rad", "true_h_dot_m_s", "true_alpha_dot_rad_s")


def law_force(law, q, qd):
    """F = c q' + k(q) q, k(q) = sum_i k_i q^i (common/virtual_law.h)."""
    return sum(k * q ** (i + 1) for i, k in enumerate(law["stiffness_poly"])) + law["damping"] * qd


def band_split(e, rate_hz, spread):
    """NRMSE (%, of the target's standard deviation `spread`) of the error e in each of BANDS_HZ
    (its mean removed, as the law's constant bias is not ripple; the total keeps it)."""
    p = np.abs(np.fft.rfft(e - e.mean())) ** 2
    f = np.fft.rfftfreq(len(e), 1.0 / rate_hz)
    p *= np.mean((e - e.mean()) ** 2) / p.sum()
    return [100 * np.sqrt(p[(f >= lo) & (f < hi)].sum()) / spread for lo, hi in BANDS_HZ]


def log_figures(path, scenario):
    """Per DOF: total NRMSE (%) of the measured force against the law on the true state, over the
    samples with the law fully on (vsds fidelity's window), and its split over BANDS_HZ."""
    x = tr.read_log(path, LOG_COLS)
    on = (x["law_scale"] >= 1 - 1e-12) & (x["t"] <= DURATION_S)  # then the stop sequence
    rate = 1.0 / (x["t"][1] - x["t"][0])
    laws = json.load(open(os.path.join(ROOT, scenario)))["virtual"]
    out = {}
    for dof, meas, ref, q, qd in (
            ("plunge", "force_n", "ref_plunge_n", "true_h_m", "true_h_dot_m_s"),
            ("pitch", "torque_nm", "ref_pitch_nm", "true_alpha_rad", "true_alpha_dot_rad_s")):
        target = law_force(laws[dof], x[q][on], x[qd][on])
        e = x[meas][on] - target
        spread = target.std()
        out[dof] = {"total": 100 * np.sqrt(np.mean(e ** 2)) / spread,
                    "bands": band_split(e, rate, spread),
                    "observer_bands": band_split(x[ref][on] - target, rate, spread),
                    "target_std": spread}
    return out


def one_run(vsds, work, design, case, tag, rig_path, config, seed):
    stem = os.path.join(work, "%s_%s_%s_s%d" % (design, case, tag, seed))
    if not os.path.exists(stem + ".json"):
        scenario = "data/scenarios/%s.json" % case
        log = stem + ".csv"
        vl.run([vsds, "run", "--config", config, "--scenario", scenario, "--rig", "sim",
                "--rig-params", rig_path, "--duration", repr(DURATION_S), "--seed", str(seed),
                "--log", log, "--summary", stem + "_summary.json"])
        vl.run([vsds, "fidelity", log, "--out", stem + "_fidelity.json"])
        fid = json.load(open(stem + "_fidelity.json"))
        res = {"vsds_fidelity": {d: fid["dofs"][d]["tracking_nrmse_percent"] for d in DOFS},
               "log": log_figures(log, scenario),
               "flutter": json.load(open(stem + "_summary.json"))["flutter"]}
        os.remove(log)  # ~90 MB
        json.dump(res, open(stem + ".json", "w"), indent=1)
    return json.load(open(stem + ".json"))


def runs(vsds, work, jobs, designs):
    """{design: {case: {variant: {seed: run}}}}; designs = {name: {config path: its counterpart
    without the friction feedforward}} (VARIANTS name the demo's two configs)."""
    rigs = {tag: rig_file(work, tag, edits) for _, tag, edits, _ in VARIANTS}
    keys = [(dn, c, tag, s) for dn in designs for c in CASES for _, tag, _, _ in VARIANTS
            for s in SEEDS]
    configs = {(dn, tag): designs[dn][config] for dn in designs for _, tag, _, config in VARIANTS}
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        done = list(pool.map(lambda k: one_run(vsds, work, k[0], k[1], k[2], rigs[k[2]],
                                               configs[(k[0], k[2])], k[3]), keys))
    res = {}
    for (dn, c, tag, s), r in zip(keys, done):
        res.setdefault(dn, {}).setdefault(c, {}).setdefault(tag, {})[str(s)] = r
    return res


# The force loop: |S| and the drive noise's share, from the config's gains
# (config/controller_config.h).
def mat(x):
    return np.atleast_2d(np.array(x, dtype=float))


def controller_from_y(g):
    """(Ak, By, Ck, Dy): the discrete UIE-LQG from y to u with r = 0, state [z_hat; x_w; x_f]."""
    A, B, C, Ts = mat(g["A"]), mat(g["B"]), mat(g["C"]), g["sample_time_s"]
    Kx, Kw, L, Kd = mat(g["Kx"]), mat(g["Kw"]), mat(g["L"]), mat(g["Kd"])
    Af, Bf, Cf = mat(g["Gf"]["A"]), mat(g["Gf"]["B"]), mat(g["Gf"]["C"])
    n, nf = A.shape[0], Af.shape[0]
    Ak = np.block([[A - B @ Kx - L @ C, -B @ Kw, np.zeros((n, nf))],
                   [np.zeros((1, n)), np.eye(1), np.zeros((1, nf))],
                   [-Bf @ Kd @ C, np.zeros((nf, 1)), Af + Bf @ Cf]])
    By = np.vstack([L, -Ts * np.eye(1), Bf @ Kd])
    Ck = np.hstack([-Kx + Kd @ C, -Kw, -Cf])
    return Ak, By, Ck, -Kd


def tf(A, B, C, D, z):
    return (C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D)[0, 0]


def zoh(A, B, Ts):
    """Exact ZOH of (A, B) by the matrix exponential of the augmented matrix."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * Ts, B * Ts
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def expm(M):
    """exp(M) by scaling and squaring of a 12-term Taylor series (M is small here)."""
    s = max(0, int(np.ceil(np.log2(max(np.linalg.norm(M, 1), 1e-300)))) + 1)
    X = M / 2 ** s
    E, term = np.eye(len(M)), np.eye(len(M))
    for k in range(1, 13):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def force_loop(config, rig, scenario):
    """Per DOF: |S| at S_FREQS_HZ (design model), the check against synthesize's report, and the
    drive noise's predicted NRMSE share per band on the design model and on the free airfoil."""
    airfoil = scenario["airfoil"]
    out = {}
    for dof, inertia in (("plunge", airfoil["mass_kg"]), ("pitch", airfoil["inertia_kg_m2"])):
        g = config["dofs"][dof]["discrete"]
        Ts = g["sample_time_s"]
        K = controller_from_y(g)
        A, B, C = mat(g["A"]), mat(g["B"]), mat(g["C"])
        r = rig[dof]
        dm = r["drive_model"]
        Ad, Bd = zoh(mat(dm["A"]), mat(dm["B"]), Ts)
        Cd = mat(dm["C"])
        m_r, b = r["moving_inertia"]["value"], r["friction"]["viscous"]["value"]
        sigma = r["input_noise_v"]["value"]
        phi = np.exp(-2 * np.pi * r["input_noise_bandwidth_hz"]["value"] * Ts)

        def at(f, free):
            z = np.exp(2j * np.pi * f * Ts)
            s = 2j * np.pi * f
            share = inertia * s / ((inertia + m_r) * s + b) if free else 1.0
            loop = -tf(*K, z) * tf(A, B, C, np.zeros((1, 1)), z) * share
            pw = tf(Ad, Bd, Cd, np.zeros((1, 1)), z) * share
            # one-sided PSD of w[k] = phi w[k-1] + sigma sqrt(1 - phi^2) e[k], V^2/Hz
            psd = 2 * Ts * sigma ** 2 * (1 - phi ** 2) / abs(1 - phi / z) ** 2
            return 1 / (1 + loop), abs(pw) ** 2 * psd

        rep = config["dofs"][dof]["report"]["sampled"]
        grid = np.linspace(0.05, 0.5 / Ts, 40000)  # 0.125 Hz: |S| and the PSD are smooth
        d = {"sensitivity": {repr(f): abs(at(f, False)[0]) for f in S_FREQS_HZ},
             "sensitivity_free": {repr(f): abs(at(f, True)[0]) for f in S_FREQS_HZ},
             "synthesize_check": {"2 Hz": [abs(at(2.0, False)[0]), rep["sensitivity_2hz"]],
                                  "3 Hz": [abs(at(3.0, False)[0]), rep["sensitivity_3hz"]]}}
        for free in (False, True):
            v = [at(f, free) for f in grid]
            sens = np.array([abs(x[0]) for x in v])
            force_psd = np.array([abs(x[0]) ** 2 * x[1] for x in v])
            key = "free" if free else "model"
            d["peak_" + key] = [float(sens.max()), float(grid[sens.argmax()])]
            band = (grid >= 20) & (grid <= 200)
            d["max_20_200_" + key] = float(sens[band].max())
            # Bode's sensitivity integral (discrete): the mean of ln|S| over 0..Nyquist is >= 0
            # for a stable loop, so by Jensen the mean of |S|^2 is >= 1: white transducer noise
            # reaches the measured force at least at its own variance, whatever the design.
            d["mean_log_s_" + key] = float(np.mean(np.log(sens)))
            d["mean_s2_" + key] = float(np.mean(sens ** 2))
            d["drive_noise_var_" + key] = [
                float(np.trapz(force_psd[(grid >= lo) & (grid < hi)],
                               grid[(grid >= lo) & (grid < hi)])) for lo, hi in BANDS_HZ]
        d["synthesize_check"]["peak"] = [d["peak_model"][0], rep["sensitivity_peak"]]
        out[dof] = d
    return out


def summarize(res):
    """Seed means per case, variant and DOF; the LCO against the ideal springs (the demo's
    summaries, the same seed and duration) on the default rig."""
    out = {}
    for c, variants in res.items():
        ideal = json.load(open(os.path.join(ROOT, "reports/demo/summary_%s_ideal.json" % c)))
        for tag in ("default", "default_no_ff"):
            f = variants[tag]["1"]["flutter"]
            out.setdefault(c, {}).setdefault("lco_" + tag, {
                "alpha": f["alpha_amplitude_rad"] / ideal["flutter"]["alpha_amplitude_rad"],
                "h": f["h_amplitude_m"] / ideal["flutter"]["h_amplitude_m"],
                "frequency": f["frequency_hz"] / ideal["flutter"]["frequency_hz"]})
        for tag, seeds in variants.items():
            for dof in DOFS:
                fid = [s["vsds_fidelity"][dof] for s in seeds.values()]
                log = [s["log"][dof] for s in seeds.values()]
                mean = lambda xs: float(np.mean(xs))  # noqa: E731
                sd = lambda xs: float(np.std(xs, ddof=1)) if len(xs) > 1 else 0.0  # noqa: E731
                out.setdefault(c, {}).setdefault(tag, {})[dof] = {
                    k: mean([f[k] for f in fid]) for k in
                    ("total", "observer", "loop", "sensor", "total_in_band")}
                o = out[c][tag][dof]
                o["total_sd"] = sd([f["total"] for f in fid])
                o["numpy_total"] = mean([l["total"] for l in log])
                for b in ("bands", "observer_bands"):
                    o[b] = [mean([l[b][i] for l in log]) for i in range(len(BANDS_HZ))]
                o["target_std"] = mean([l["target_std"] for l in log])
    return out


def sweep_figures(path):
    """Per `vsds sweep` file: the bisected onset ratio (VSDS / ideal springs) and per grid
    airspeed the flutter mode's damping and frequency ratios (tap ensembles) below the onset or
    the LCO's α, h and frequency ratios and the tracking NRMSE above it."""
    s = json.load(open(path))
    on = {r["rig"]: r["onset"]["bisection"]["speed_mps"] for r in s["rigs"]}
    pts = {}
    for p in s["points"]:
        if not p["bisection"]:
            pts.setdefault(p["airspeed_mps"], {})[p["rig"]] = p
    rows = []
    for u, d in sorted(pts.items()):
        sim, ideal = d["sim"], d["ideal"]
        row = {"airspeed_mps": u, "lco": bool(sim["lco"] and ideal["lco"])}
        if row["lco"]:
            row.update({"alpha": sim["alpha_amplitude_rad"] / ideal["alpha_amplitude_rad"],
                        "h": sim["h_amplitude_m"] / ideal["h_amplitude_m"],
                        "frequency": sim["lco_frequency_hz"] / ideal["lco_frequency_hz"],
                        "nrmse": sim["tracking_nrmse_percent"]})
        else:
            r = sim["ensemble_ratio_to_ideal"]
            row.update({"damping": r["damping_ratio"], "frequency": r["frequency"]})
        rows.append(row)
    return {"onset_ratio": on["sim"] / on["ideal"], "points": rows}


def sweeps(vsds, work, config, jobs):
    """`vsds sweep` of both cases with `config` at the demo's sweep airspeeds and settings
    (reports/demo/sweep_CASE: its duration, taps, tap size, seed)."""
    out = {}
    for c in CASES:
        demo = os.path.join(ROOT, "reports/demo/sweep_%s/sweep.json" % c)
        inputs = json.load(open(demo))["inputs"]
        d = os.path.join(work, "sweep_%s" % c)
        if not os.path.exists(os.path.join(d, "sweep.json")):
            vl.run([vsds, "sweep", "--config", config, "--scenario", "data/scenarios/%s.json" % c,
                    "--airspeeds", ",".join(repr(a) for a in inputs["airspeeds_mps"]), "--rig",
                    "sim", "--duration", repr(inputs["duration_s"]), "--taps",
                    str(inputs["taps"]), "--tap-counts", repr(inputs["tap_counts"]), "--seed",
                    str(inputs["seed"]), "--jobs", str(jobs), "--out", d])
        out[c] = {"demo": sweep_figures(demo),
                  "ripple": sweep_figures(os.path.join(d, "sweep.json"))}
    return out


def sweep_table(sw):
    L = ["| case | airspeed [m/s] | demo's design | ripple band |", "|---|---|---|---|"]
    for c in CASES:
        L.append("| %s | bisected onset / ideal | %s |" % (c, " | ".join(
            "%.4f" % sw[c][dn]["onset_ratio"] for dn in ("demo", "ripple"))))
        for a, b in zip(sw[c]["demo"]["points"], sw[c]["ripple"]["points"]):
            cell = lambda r: ("LCO α %.4f, h %.4f, f %.4f; NRMSE %.2f / %.2f" % (  # noqa: E731
                r["alpha"], r["h"], r["frequency"], *r["nrmse"]) if r["lco"] else
                "damping %.3f, f %.4f" % (r["damping"], r["frequency"]))
            L.append("| %s | %.3f | %s | %s |" % (c, a["airspeed_mps"], cell(a), cell(b)))
    return L


def synthesis_figures(config_path):
    """The factors synthesize chose per DOF (the config's report; None: not in that config)."""
    dofs = json.load(open(config_path))["dofs"]
    return {d: {k: dofs[d]["report"].get(k) for k in (
        "integral_weight_scale", "uie_weight_scale", "sensitivity_ripple_max")} for d in DOFS}


def main():
    vsds, work, _tmp, jobs = fc.bench_setup(__doc__, "vsds_tracking_budget_")
    rig = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    ripple = ripple_configs(vsds, work)
    designs = {"demo": {CONFIG: os.path.join(ROOT, CONFIG),
                        CONFIG_NO_FEEDFORWARD: os.path.join(ROOT, CONFIG_NO_FEEDFORWARD)},
               "ripple": {CONFIG: ripple["with"], CONFIG_NO_FEEDFORWARD: ripple["without"]}}
    res = runs(vsds, work, jobs, designs)
    out = {"generator": "tests/bench/tracking_budget.py",
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
           "config": CONFIG, "seeds": list(SEEDS), "duration_s": DURATION_S, "rig": rig,
           "bands_hz": [list(b) for b in BANDS_HZ], "runs": res,
           "summary": {dn: summarize(r) for dn, r in res.items()},
           "force_loop": {dn: {c: force_loop(json.load(open(designs[dn][CONFIG])), rig, json.load(
               open(os.path.join(ROOT, "data/scenarios/%s.json" % c)))) for c in CASES}
               for dn in designs},
           "synthesis": {dn: synthesis_figures(designs[dn][CONFIG]) for dn in designs},
           "sweeps": sweeps(vsds, work, ripple["with"], jobs)}
    json.dump(out, open(os.path.join(ROOT, "reports/bench/tracking_budget.json"), "w"), indent=1)
    open(os.path.join(ROOT, "reports/bench/tracking_budget.md"), "w").write(render(out))


TITLES = {tag: title for title, tag, _, _ in VARIANTS}
DESIGN_TITLES = {"demo": "the demo's fidelity design (controller_fidelity_friction.json)",
                 "ripple": "the same design with data/designs/fidelity.json's ripple band "
                           "(20-200 Hz)"}


def quadrature_share(a, b):
    """The part of a that b lacks, in quadrature (independent sources: variances add)."""
    return float(np.sqrt(max(a * a - b * b, 0.0)))


def budget_table(summary):
    L = ["| case | rig | DOF | NRMSE | observer | loop | transducer | %s [Hz] |" % " | ".join(
        "%g-%g" % b for b in BANDS_HZ), "|---" * (7 + len(BANDS_HZ)) + "|"]
    for c in CASES:
        for _, tag, _, _ in VARIANTS:
            for dof in DOFS:
                x = summary[c][tag][dof]
                L.append("| %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %s |" % (
                    c, TITLES[tag], dof, x["total"], x["observer"], x["loop"], x["sensor"],
                    " | ".join("%.2f" % b for b in x["bands"])))
    return L


def shares_table(summary):
    """Each source's share of the NRMSE: the default rig's against the rig without it."""
    L = ["| case | DOF | NRMSE | drive noise | transducer | encoders | dry friction (and its "
         "feedforward) | all four off |", "|---|---|---|---|---|---|---|---|"]
    for c in CASES:
        for dof in DOFS:
            t = lambda tag: summary[c][tag][dof]["total"]  # noqa: E731
            L.append("| %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |" % (
                c, dof, t("default"), quadrature_share(t("default"), t("no_drive")),
                quadrature_share(t("default"), t("no_transducer")),
                quadrature_share(t("default"), t("unquantized")),
                quadrature_share(t("default"), t("no_dry")), t("all_off")))
    return L


def required_sensitivity(summary, c, dof):
    """The factor by which |S| over 20-200 Hz would have to fall for a 2 % NRMSE, the rest of the
    spectrum and the observer's share in that band (which the loop passes, not rejects) held;
    None when the rest alone exceeds 2 %."""
    x = summary[c]["default"][dof]
    i = [k for k, (lo, hi) in enumerate(BANDS_HZ) if lo >= 20 and hi <= 200]
    band = sum(x["bands"][k] ** 2 for k in i)
    obs = sum(x["observer_bands"][k] ** 2 for k in i)
    fixed = sum(b * b for k, b in enumerate(x["bands"]) if k not in i) + min(obs, band)
    if fixed >= TARGET_PERCENT ** 2:
        return None, np.sqrt(fixed)
    return float(np.sqrt((TARGET_PERCENT ** 2 - fixed) / (band - min(obs, band)))), np.sqrt(fixed)


def loop_table(out, dn):
    L = ["| case | DOF | plant | %s | max 20-200 Hz | peak (Hz) | mean ln\\|S\\| (Bode: 0) | "
         "mean \\|S\\|^2 (Jensen: >= 1) |" % " | ".join("%g Hz" % f for f in S_FREQS_HZ),
         "|---" * (7 + len(S_FREQS_HZ)) + "|"]
    for dof in DOFS:
        d = out["force_loop"][dn]["case1"][dof]
        for key, title, sens in (("model", "design model", d["sensitivity"]),
                                 ("free", "free airfoil", d["sensitivity_free"])):
            L.append("| case1 | %s | %s | %s | %.3g | %.3g (%.0f) | %.3g | %.3g |" % (
                dof, title, " | ".join("%.3g" % sens[repr(f)] for f in S_FREQS_HZ),
                d["max_20_200_" + key], d["peak_" + key][0], d["peak_" + key][1],
                d["mean_log_s_" + key], d["mean_s2_" + key]))
    return L


def drive_table(out, dn):
    """The drive noise's NRMSE share per band: predicted (|P S|^2 x its spectrum) and measured."""
    L = ["| case | DOF | %s |" % " | ".join("%g-%g Hz" % b for b in BANDS_HZ),
         "|---" * (2 + len(BANDS_HZ)) + "|"]
    for c in CASES:
        for dof in DOFS:
            sm = out["summary"][dn][c]
            spread = sm["default"][dof]["target_std"]
            d = out["force_loop"][dn][c][dof]
            cells = []
            for k in range(len(BANDS_HZ)):
                meas = quadrature_share(sm["default"][dof]["bands"][k],
                                        sm["no_drive"][dof]["bands"][k])
                cells.append("%.2f / %.2f / %.2f" % (
                    100 * np.sqrt(d["drive_noise_var_model"][k]) / spread,
                    100 * np.sqrt(d["drive_noise_var_free"][k]) / spread, meas))
            L.append("| %s | %s | %s |" % (c, dof, " | ".join(cells)))
    return L


def transducer_floor(rig, dof, spread):
    """The transducer's white noise and quantization (%, of the target's spread): by Bode's
    integral no stable loop leaves less of it in the measured force."""
    t = rig[dof]["transducer"]
    return 100 * np.hypot(t["noise"]["value"], t["resolution"]["value"] / np.sqrt(12)) / spread


def floor_table(out, rig):
    """The floor of any force loop: the transducer's (Bode) and the observer's part (the
    reference itself, which a loop that tracks the flutter band to the crossover follows), in
    quadrature, per design."""
    L = ["| case | DOF | transducer floor | observer, demo's / ripple band | floor, demo's / "
         "ripple band | NRMSE, demo's / ripple band |", "|---|---|---|---|---|---|"]
    for c in CASES:
        for dof in DOFS:
            xs = [out["summary"][dn][c]["default"][dof] for dn in ("demo", "ripple")]
            tf_ = transducer_floor(rig, dof, xs[0]["target_std"])
            L.append("| %s | %s | %.2f | %s | %s | %s |" % (
                c, dof, tf_, " / ".join("%.2f" % x["observer"] for x in xs),
                " / ".join("%.2f" % np.hypot(tf_, x["observer"]) for x in xs),
                " / ".join("%.2f" % x["total"] for x in xs)))
    return L


def render(out):
    dm, rp = out["summary"]["demo"], out["summary"]["ripple"]
    L = ["**The tracking NRMSE budget** (issue 15), generated by `tests/bench/tracking_budget.py` "
         "on %s; do not edit." % out["date"], "",
         "The demo's fidelity runs (`vsds run --rig sim`, %g s, seeds %s, means; the seeds "
         "differ by at most %.2f points) on copies of data/rig/default.json with one source "
         "removed at a time, then `vsds fidelity` on each log: NRMSE of the measured force "
         "against the law on the true state (%%, of the target's standard deviation), its "
         "observer (law on the estimated state vs on the true one), loop (measured vs "
         "reference) and transducer (measured vs true, its bias included) parts; and, from the "
         "log with numpy (its total agrees with `vsds fidelity`'s to %.3f points), the "
         "NRMSE's spectrum in bands (mean removed)." % (
             out["duration_s"], ", ".join(map(str, out["seeds"])),
             max(x[d]["total_sd"] for s in out["summary"].values() for c in s.values()
                 for k, x in c.items() if not k.startswith("lco") for d in DOFS),
             max(abs(x[d]["total"] - x[d]["numpy_total"]) for s in out["summary"].values()
                 for c in s.values() for k, x in c.items() if not k.startswith("lco")
                 for d in DOFS)), "",
         "### %s" % DESIGN_TITLES["demo"], ""] + budget_table(dm)
    L += ["", "Each source's share (the default rig's NRMSE against the rig without it, in "
          "quadrature; 'dry friction' removes the rig's Coulomb and Stribeck terms and the "
          "controller's feedforward of them):", ""] + shares_table(dm)
    L += ["", "The force loop's disturbance sensitivity |S| = 1/|1 + L| (sampled loop, from the "
          "config's discrete gains; %s) on the design model synthesize sees (the airfoil "
          "restrained, as in the chirp) and with the free airfoil sharing the drive force "
          "(F_s/F_d = M s/((M + m_r) s + b): plunge %.2f of it above the airfoil's modes):" % (
              "; ".join("%s |S| at 2 Hz %.6g against synthesize's %.6g" % (
                  d, out["force_loop"]["demo"]["case1"][d]["synthesize_check"]["2 Hz"][0],
                  out["force_loop"]["demo"]["case1"][d]["synthesize_check"]["2 Hz"][1])
                  for d in DOFS), 0.851 / (0.851 + 1.2)), ""] + loop_table(out, "demo")
    L += ["", "The drive noise's share per band, predicted from |P S|^2 and the rig file's noise "
          "spectrum on the design model / on the free airfoil / measured (default rig against "
          "drive noise off, in quadrature):", ""] + drive_table(out, "demo")
    L += ["", "What |S| over 20-200 Hz a 2 % NRMSE would need, the rest of the spectrum and the "
          "observer's share in that band held:", "",
          "| case | DOF | NRMSE outside 20-200 Hz and observer in it | \\|S\\| 20-200 Hz x |",
          "|---|---|---|---|"]
    for c in CASES:
        for dof in DOFS:
            k, fixed = required_sensitivity(dm, c, dof)
            L.append("| %s | %s | %.2f | %s |" % (c, dof, fixed, "not reachable" if k is None
                                                   else "%.2f" % k))
    syn = out["synthesis"]["ripple"]
    L += ["", "### %s" % DESIGN_TITLES["ripple"], "",
          "`vsds synthesize` raised the UIE state weight x%.3g (plunge) / x%.3g (pitch) (max |S| "
          "over 20-200 Hz %.3g / %.3g on the design model; integral weight x%.3g / x%.3g)." % (
              syn["plunge"]["uie_weight_scale"], syn["pitch"]["uie_weight_scale"],
              syn["plunge"]["sensitivity_ripple_max"], syn["pitch"]["sensitivity_ripple_max"],
              syn["plunge"]["integral_weight_scale"], syn["pitch"]["integral_weight_scale"]),
          ""] + budget_table(rp)
    L += [""] + shares_table(rp) + [""] + loop_table(out, "ripple")
    L += ["", "LCO against the ideal springs (the demo's ideal-spring summaries, seed 1, 60 s): "
          "α / h / frequency ratio.", "", "| case | demo's design | ripple band |",
          "|---|---|---|"]
    for c in CASES:
        L.append("| %s | %s |" % (c, " | ".join("%.4f / %.4f / %.4f" % (
            s[c]["lco_default"]["alpha"], s[c]["lco_default"]["h"],
            s[c]["lco_default"]["frequency"]) for s in (dm, rp))))
    L += ["", "`vsds sweep` of both cases at the demo's sweep airspeeds and settings (60 s runs, "
          "8 taps of the encoder-sized tap, onset bisection): the demo's own sweeps "
          "(reports/demo/sweep_CASE) and the ripple-band design. Ratios to the ideal springs in "
          "the same sweep (below the onset the flutter mode's damping and frequency, tap "
          "ensembles; above it the LCO), and the tracking NRMSE plunge / pitch of each LCO run:",
          ""] + sweep_table(out["sweeps"])
    L += ["", "The floor of any force loop on this rig and velocity estimate: the transducer's "
          "noise (%%, Bode: the mean of |S|^2 over the Nyquist band is at least 1, the table's "
          "last column above) and the observer's part (the reference itself), in quadrature, "
          "against the %g %% target:" % TARGET_PERCENT, ""] + floor_table(out, out["rig"])
    L += ["", READING, ""]
    return "\n".join(L)


READING = (
    "Reading: with all four sources off the loop tracks its reference almost exactly, so the "
    "budget is those four sources. On the demo's design the largest are the dry friction's steps "
    "at the velocity reversals (plunge) and the drive noise (pitch), both between the flutter "
    "band and the crossover, where the force loop's |S| on the free airfoil is near or above 1 "
    "(the airfoil shares the drive force with the rig's moving parts, so the loop gain is lower "
    "than on the restrained model synthesize designs on). No choice of |S| over 20-200 Hz alone "
    "reaches the target where the rest of the spectrum and the reference's own error already "
    "exceed it. The ripple band raises the UIE weight to the peak bound and roughly halves the "
    "plunge NRMSE, lowers the pitch one, and keeps the LCO against the ideal springs; what is "
    "left approaches the floor of the last table: the transducer's noise, which no loop lowers, "
    "and the encoders' quantization through the velocity estimate into the reference, which a "
    "loop that tracks its reference up to its crossover passes (above the crossover it is "
    "filtered, so that floor is approximate). Where the floor itself is at or above the target, "
    "a 2 % NRMSE needs a quieter velocity estimate (finer encoders, or a MESO tuned against "
    "quantization noise) or a quieter transducer, not a different force loop. The NRMSE is "
    "relative to the law's force, and none of these sources grows with the motion: in the sweeps "
    "it falls as the limit cycle grows, and the ripple-band design meets the target on both DOFs "
    "at the sweeps' higher airspeeds, not at the scenarios' own, just above the onset.")


if __name__ == "__main__":
    main()
