#!/usr/bin/env python3
"""Issue 15: the subcritical tap against the encoders' resolution, and the tap sized to it.

The demo's fidelity design with the velocity gain correction and the friction feedforward ("both"
of tests/bench/velocity_gain_correction.py) fitted, at 0.8 x case 1's onset, flutter-mode damping
ratios of 0.20 or 0.40 depending on the tap's noise seed. This bench:
  1. diagnosis, case 1 at 0.8 x the linear onset, "both", 8 taps (`vsds sweep`, seed 1): the
     per-tap fit (damping ratio, frequency, fit % of h and alpha) with the scenario's tap
     (`--tap-counts 0`: 0.01 rad, 16 pitch counts) on the default rig, on copies of it with the
     plunge encoder and with both encoders unquantized (10^9 counts per revolution), with the fit
     window cut to the first 2 s of the decay, and with the encoder-sized tap (32 counts); for the
     scenario's and the 32-count tap, each tap re-run by `vsds run` with its seed and logged: the
     motion's amplitude in encoder counts over the first 0.5 s after the release, the time until
     each DOF's envelope falls below one count, and an independent fit (the eigenvalue
     realization algorithm, numpy, order 4, on the true state block-averaged to 100 Hz over the
     first 3 s of the decay) of alpha alone and of h and alpha together;
  2. the ideal springs' own fit with both taps (what the bigger tap costs in nonlinearity);
  3. `vsds sweep` of both scenarios, "neither" and "both", with the encoder-sized tap (the
     default), the ideal springs alongside, 0.8 ... 1.3 x the linear onset, 60 s runs, 8 taps,
     bisection to 0.2 %: onset, damping and frequency at 0.8 / 0.9 x, LCO at 1.03 ... 1.3 x.
Writes reports/bench/tap_resolution.md and .json.

    /usr/bin/python3 tests/bench/tap_resolution.py --build-dir build [--work DIR] [--jobs 1]
"""
import copy
import datetime
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import friction_compensation as fc  # noqa: E402 (bench_setup)
import velocity_gain_correction as vg  # noqa: E402 (configs, FACTORS, LCO_FACTORS)
import vsds_linear as vl  # noqa: E402 (run, setv, ROOT)

ROOT = vl.ROOT
TAPS = 8
FIT_RATE_HZ = 100.0  # the sweep's (ModalFitOptions::fit_rate_hz)
ERA_WINDOW_S = 3.0   # the decay is within a count of rest after ~1.3 s (16 counts) / ~2 s (32)
DIAG = [("scenario tap, default rig", "t16", 0, None, ()),
        ("scenario tap, plunge encoder unquantized", "t16_h", 0, ("plunge",), ()),
        ("scenario tap, both encoders unquantized", "t16_hp", 0, ("plunge", "pitch"), ()),
        ("scenario tap, fit window 2 s", "t16_w2", 0, None, ("--fit-window", "2")),
        ("32-count tap, default rig", "t32", 32, None, ())]
LOGGED = ("t16", "t32")


def counts_per_unit(rig):
    return {d: rig[d]["encoder"]["counts_per_rev"]["value"] /
            rig[d]["encoder"]["travel_per_motor_rev"]["value"] for d in ("plunge", "pitch")}


def read_log(path, cols=("t", "law_scale", "true_h_m", "true_alpha_rad")):
    """The columns `cols` of a `vsds run` CSV log, as {name: array}."""
    with open(path) as f:
        skip = 0
        for line in f:
            if not line.startswith("#"):
                names = line.strip().split(",")
                break
            skip += 1
    x = np.loadtxt(path, delimiter=",", skiprows=skip + 1, usecols=[names.index(c) for c in cols])
    return {c: x[:, i] for i, c in enumerate(cols)}


def era_modes(y, ts, order=4, rows=25):
    """Poles (continuous, Im >= 0) of the free decay y[k] = C A^k x0 (N x p) by the eigenvalue
    realization algorithm: SVD of the block Hankel matrix, shift-invariance of its range."""
    n, p = y.shape
    cols = n - rows
    h = np.vstack([y[i:i + cols].T for i in range(rows + 1)])  # (rows + 1) p x cols
    u, s, vt = np.linalg.svd(h[:rows * p], full_matrices=False)
    u1, s1 = u[:, :order], s[:order]
    obs = u1 * np.sqrt(s1)
    a = np.linalg.lstsq(obs[:-p], obs[p:], rcond=None)[0]
    lam = np.log(np.linalg.eigvals(a).astype(complex)) / ts
    return [l for l in lam if l.imag > 0]


def flutter_mode(poles, f_hz):
    if not poles:
        return None
    l = min(poles, key=lambda z: abs(z.imag / (2 * np.pi) - f_hz))
    return {"damping_ratio": -l.real / abs(l), "frequency_hz": l.imag / (2 * np.pi)}


def decay_figures(log, cpu, f_hz):
    t, h, a = log["t"], log["true_h_m"], log["true_alpha_rad"]
    i0 = int(np.argmax(log["law_scale"] >= 1 - 1e-12))
    rate = 1.0 / (t[1] - t[0])
    late = slice(len(t) - len(t) // 4, len(t))
    out = {}
    for dof, q in (("plunge", h), ("pitch", a)):
        q = (q - q[late].mean()) * cpu[dof]
        blk = int(0.5 * rate)
        env = [np.ptp(q[k:k + blk]) / 2 for k in range(i0, len(q) - blk, blk)]
        out[dof] = {"counts_first_0.5s": env[0],
                    "seconds_above_one_count": 0.5 * next((k for k, e in enumerate(env) if e < 1),
                                                          len(env))}
    f = int(round(rate / FIT_RATE_HZ))
    m = int(ERA_WINDOW_S * FIT_RATE_HZ)
    y = np.column_stack([1e3 * h[i0:i0 + m * f].reshape(m, f).mean(axis=1),
                         1e3 * a[i0:i0 + m * f].reshape(m, f).mean(axis=1)])
    out["era_alpha"] = flutter_mode(era_modes(y[:, 1:], f / rate), f_hz)
    out["era_joint"] = flutter_mode(era_modes(y, f / rate), f_hz)
    return out


def diagnosis(vsds, work, cfg, uf, jobs):
    base = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    u = 0.8 * uf
    res = {"airspeed_mps": u, "variants": {}}
    for title, tag, counts, unquantized, extra in DIAG:
        rig_args = []
        if unquantized:
            rig = copy.deepcopy(base)
            for d in unquantized:
                vl.setv(rig[d]["encoder"], "counts_per_rev", 1e9)
            rp = os.path.join(work, "rig_%s.json" % tag)
            json.dump(rig, open(rp, "w"), indent=1)
            rig_args = ["--rig-params", rp]
        d = os.path.join(work, "diag_%s" % tag)
        if not os.path.exists(os.path.join(d, "sweep.json")):
            vl.run([vsds, "sweep", "--config", cfg, "--scenario", "data/scenarios/case1.json",
                    "--airspeeds", repr(u), "--rig", "sim", "--no-bisect", "--taps", str(TAPS),
                    "--tap-counts", str(counts), "--jobs", str(jobs), "--out", d] + rig_args +
                   list(extra))
        sw = json.load(open(os.path.join(d, "sweep.json")))
        sim = [p for p in sw["points"] if p["rig"] == "sim"][0]
        ideal = [p for p in sw["points"] if p["rig"] == "ideal"][0]
        v = {"title": title, "tap_counts": counts, "ideal": ideal["flutter_mode"],
             "ratio": sim["ensemble_ratio_to_ideal"], "taps": []}
        f_lin = sim["linear_flutter_mode"]["frequency_hz"]
        for k, tap in enumerate(sim["taps"]):
            row = {"seed": tap["seed"], "flutter_mode": tap["flutter_mode"],
                   "fit_percent": tap["fit_percent"]}
            if tag in LOGGED:
                scen = [os.path.join(d, "scenarios", s) for s in
                        os.listdir(os.path.join(d, "scenarios")) if "_sim_" in s][0]
                log = os.path.join(work, "tap.csv")
                vl.run([vsds, "run", "--config", cfg, "--scenario", scen, "--rig", "sim", "--seed",
                        str(tap["seed"]), "--duration", "30", "--log", log] + rig_args)
                row.update(decay_figures(read_log(log), counts_per_unit(base), f_lin))
                os.remove(log)
            v["taps"].append(row)
        res["variants"][tag] = v
    return res


def sweeps(vsds, work, cfgs, jobs):
    res = {}
    for case in ("case1", "case2"):
        uf = json.loads(vl.run([vsds, "flutter", "--scenario", "data/scenarios/%s.json" % case,
                                "--json"]))["flutter_speed_mps"]
        for tag in ("neither", "both"):
            d = os.path.join(work, "sweep_%s_%s" % (tag, case))
            if not os.path.exists(os.path.join(d, "sweep.json")):
                vl.run([vsds, "sweep", "--config", cfgs[tag], "--scenario",
                        "data/scenarios/%s.json" % case, "--airspeeds",
                        ",".join(repr(f * uf) for f in vg.FACTORS), "--rig", "sim",
                        "--bisection-tolerance", "0.002", "--duration", "60", "--taps",
                        str(TAPS), "--jobs", str(jobs), "--out", d])
            sw = os.path.join(d, "sweep.json")
            ion, ipts = vg.summary(sw, "ideal")
            on, pts = vg.summary(sw, "sim")
            v = {"ideal_onset_mps": ion, "onset_ratio": on / ion if on and ion else None,
                 "modes": {}, "lco": {}}
            for f in (0.8, 0.9):
                r = pts[repr(f)]["ensemble_ratio_to_ideal"]
                v["modes"][repr(f)] = {"damping_ratio": r["damping_ratio"],
                                       "damping_se": r["damping_standard_error"],
                                       "frequency": r["frequency"],
                                       "frequency_se": r["frequency_standard_error"]}
            for f in vg.LCO_FACTORS:
                p, ip = pts[repr(f)], ipts[repr(f)]
                v["lco"][repr(f)] = None if not (p["lco"] and ip["lco"]) else {
                    "alpha": p["alpha_amplitude_rad"] / ip["alpha_amplitude_rad"],
                    "h": p["h_amplitude_m"] / ip["h_amplitude_m"],
                    "frequency": p["lco_frequency_hz"] / ip["lco_frequency_hz"]}
            res.setdefault(case, {})[tag] = v
    return res


def main():
    vsds, work, _tmp, jobs = fc.bench_setup(__doc__, "vsds_tap_resolution_")
    cfgs = vg.configs(vsds, work)
    uf = json.loads(vl.run([vsds, "flutter", "--scenario", "data/scenarios/case1.json",
                            "--json"]))["flutter_speed_mps"]
    out = {"generator": "tests/bench/tap_resolution.py",
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
           "diagnosis": diagnosis(vsds, work, cfgs["both"], uf, jobs),
           "sweeps": sweeps(vsds, work, cfgs, jobs)}
    json.dump(out, open(os.path.join(ROOT, "reports/bench/tap_resolution.json"), "w"), indent=1)
    open(os.path.join(ROOT, "reports/bench/tap_resolution.md"), "w").write(render(out))


def mode(m):
    return "-" if not m else "%.3f / %.3f" % (m["damping_ratio"], m["frequency_hz"])


def render(out):
    dg = out["diagnosis"]
    L = ["**The subcritical tap and the encoders' resolution** (issue 15), generated by "
         "`tests/bench/tap_resolution.py` on %s; do not edit." % out["date"], "",
         "Case 1 at 0.8 x the linear onset (%.3f m/s), the demo's fidelity design with the "
         "velocity gain correction and the friction feedforward (\"both\"), 8 taps (`vsds "
         "sweep`, seed 1). Ratio: the 8-tap mean over the ideal springs' fit with the same tap "
         "(damping; frequency; +- standard error)." % dg["airspeed_mps"], "",
         "| tap, rig | ideal springs zeta / f [Hz] | ratio damping | ratio frequency | taps: "
         "zeta (fit % h / alpha) |", "|---|---|---|---|---|"]
    for tag, v in dg["variants"].items():
        r = v["ratio"]
        L.append("| %s | %s | %.3f +- %.3f | %.4f +- %.4f | %s |" % (
            v["title"], mode(v["ideal"]), r["damping_ratio"], r["damping_standard_error"],
            r["frequency"], r["frequency_standard_error"], ", ".join(
                "%.3f (%.0f / %.0f)" % (t["flutter_mode"]["damping_ratio"], *t["fit_percent"])
                for t in v["taps"])))
    L += ["", "Each tap re-run and logged: true motion's amplitude in encoder counts over the "
          "first 0.5 s after the release, seconds until the envelope (0.5 s blocks) falls below "
          "one count, and an independent fit (eigenvalue realization, numpy, order 4, first "
          "%g s of the decay at %g Hz) of alpha alone and of h and alpha together (zeta / f [Hz])."
          % (ERA_WINDOW_S, FIT_RATE_HZ), "",
          "| tap | seed | vsds sweep fit | h counts, s above 1 | alpha counts, s above 1 | "
          "ERA alpha alone | ERA h and alpha |", "|---|---|---|---|---|---|---|"]
    for tag in LOGGED:
        v = dg["variants"][tag]
        for t in v["taps"]:
            L.append("| %s | %d | %s | %.1f, %.1f | %.1f, %.1f | %s | %s |" % (
                v["title"], t["seed"], mode(t["flutter_mode"]),
                t["plunge"]["counts_first_0.5s"], t["plunge"]["seconds_above_one_count"],
                t["pitch"]["counts_first_0.5s"], t["pitch"]["seconds_above_one_count"],
                mode(t["era_alpha"]), mode(t["era_joint"])))
    L += ["", "`vsds sweep` with the encoder-sized tap (32 counts, the default), both scenarios, "
          "the ideal springs in the same sweep, 0.8 ... 1.3 x the linear onset, 60 s runs, 8 "
          "taps, bisection to 0.2 %. Ratios to the ideal springs: bisected onset; damping / "
          "frequency (8-tap mean +- standard error) at 0.8 / 0.9 x; LCO alpha / h / frequency. "
          "Targets: onset 0.3 %, damping 10 %, frequency 1 %, LCO amplitudes 2 %, LCO frequency "
          "0.5 %.", ""]
    for case, c in out["sweeps"].items():
        tags = list(c)
        L += ["| %s | %s |" % (case, " | ".join(tags)), "|---" * (len(tags) + 1) + "|",
              "| onset (ideal %.3f m/s) | %s |" % (c[tags[0]]["ideal_onset_mps"], " | ".join(
                  "%.4f" % c[t]["onset_ratio"] if c[t]["onset_ratio"] else "-" for t in tags))]
        for f in ("0.8", "0.9"):
            L.append("| damping / frequency at %s x | %s |" % (f, " | ".join(
                "%.3f +- %.3f / %.4f +- %.4f" % (
                    m["damping_ratio"], m["damping_se"], m["frequency"], m["frequency_se"])
                for m in (c[t]["modes"][f] for t in tags))))
        for f in vg.LCO_FACTORS:
            L.append("| LCO at %g x | %s |" % (f, " | ".join(
                "no LCO" if c[t]["lco"][repr(f)] is None else "%.4f / %.4f / %.4f" % (
                    c[t]["lco"][repr(f)]["alpha"], c[t]["lco"][repr(f)]["h"],
                    c[t]["lco"][repr(f)]["frequency"]) for t in tags)))
        L.append("")
    L += ["Reading: with the scenario's tap the decay is above one encoder count on each DOF for "
          "the first one to one and a half seconds only; the sweep's fit window runs on through "
          "the sub-count tail, where the VSDS renders the encoders' staircase rather than the "
          "law, and there the taps whose fit breaks down (fit % of h, and of alpha, low) come "
          "out far from the others. It is the resolution, not the loop and not the plunge "
          "channel outweighing alpha in a joint fit: the same taps agree with the plunge encoder "
          "unquantized; the fit cut to the first 2 s agrees too; and the independent fit of the "
          "first 3 s gives the same damping for alpha alone as for h and alpha together, and the "
          "same for the bad taps as for the good ones. Unquantizing both encoders also closes the "
          "0.8 x frequency gap, which the 2 s window does not: the pitch encoder's staircase "
          "lowers the realized frequency while the decay is a few counts. The encoder-sized tap "
          "keeps the decay above a count about half a second longer on each DOF and removes "
          "both; the ideal springs' fit with it moves by the cubic pitch spring's share only.",
          ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
