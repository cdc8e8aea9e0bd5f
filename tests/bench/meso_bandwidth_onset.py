#!/usr/bin/env python3
"""Issue 15: the MESO's bandwidth trades case 2's onset against the limit cycle's amplitude.

Below case 2's onset the VSDS airfoil keeps a small oscillation that the ideal springs do not have,
and the onset criterion sees it early (reports/bench/vsds_linear.md: it goes with the dry friction
off, with the quantization off, or with a pitch encoder ten times finer). The pitch encoder's
counts reach the loop through the MESO, so its bandwidth is the software's lever on that
quantization: a narrower observer smooths the staircase and lags the motion. This study puts the
demo's tuned MESO (reports/demo/meso.json) beside bandwidth-parameterized ones (all three poles at
-w, gains 3w, 3w^2, w^3) in the campaign's design (the demo's fidelity design with its friction
feedforward, `vsds synthesize` from the demo's artefacts), and runs `vsds sweep` on the default rig
for both scenarios at the demo's 0.97 / 1.03 / 1.1 x the linear onset with the demo's tap, seed
and bisection (1e-3), one tap, and the onset bisected over 8 seeds (--onset-seeds; the ideal
springs ignore the seed). Ratios are to the ideal springs of the same sweep: the onset (the
seeds' mean with its standard error, and their scatter), and LCO alpha / h / frequency at 1.03
and 1.1 x. Targets (issue 15): onset 0.3 %, LCO amplitudes 2 %, LCO frequency 0.5 %.
Writes reports/bench/meso_bandwidth_onset.md and .json.

    /usr/bin/python3 tests/bench/meso_bandwidth_onset.py --build-dir build [--work DIR] [--jobs 2]
"""
import datetime
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import friction_compensation as fc  # noqa: E402 (bench_setup, synthesize_fidelity_variant, DEMO)
import vsds_linear as vl  # noqa: E402 (run, ROOT)

ROOT = vl.ROOT
DEMO = fc.DEMO
BANDWIDTHS_RAD_S = (150, 200, 250, 300, 600)
ONSET_SEEDS = 8  # vsds sweep --onset-seeds (the demo's campaign_onset_seeds)
GRID = (2, 3, 4)  # indices of the demo sweep's airspeeds: 0.97, 1.03, 1.1 x the linear onset
LCO_GRID = (3, 4)


def meso_files(work):
    """[(tag, title, MESO file)]: the demo's tuned observer and the bandwidth ones."""
    tuned = json.load(open(os.path.join(DEMO, "meso.json")))
    out = [("tuned", "tuned (reports/demo/meso.json)", os.path.join(DEMO, "meso.json"),
            [tuned["p1"], tuned["p2"], tuned["p3"]])]
    for w in BANDWIDTHS_RAD_S:
        gains = [3.0 * w, 3.0 * w * w, float(w) ** 3]
        path = os.path.join(work, "meso_w%d.json" % w)
        json.dump({"format": "vsds.meso/1", "p1": gains[0], "p2": gains[1], "p3": gains[2],
                   "rate_hz": tuned["rate_hz"]}, open(path, "w"), indent=1)
        out.append(("w%d" % w, "poles at -%d rad/s" % w, path, gains))
    return out


def poles(gains):
    """The continuous linearized MESO's poles (roots of s^3 + p1 s^2 + p2 s + p3)."""
    r = np.roots([1.0, *gains])
    return sorted(r, key=lambda z: abs(z))


def point(sweep, rig, u):
    for p in sweep["points"]:
        if p["rig"] == rig and not p.get("bisection") and abs(p["airspeed_mps"] - u) <= 1e-6 * u:
            return p
    return None


def onset(sweep, rig):
    o = [r["onset"] for r in sweep["rigs"] if r["rig"] == rig][0]
    b, e = o["bisection"], o.get("extrapolation", {})
    return (b["speed_mps"] if b.get("found") else None,
            e.get("speed_mps") if e.get("found") else None)


def run_variant(vsds, work, tag, meso, jobs):
    cfg = os.path.join(work, "controller_%s.json" % tag)
    if not os.path.exists(cfg):
        extra = {"meso": {"file": meso},
                 "friction_compensation": {"file": os.path.join(DEMO, "friction.json")}}
        fc.synthesize_fidelity_variant(vsds, extra, os.path.join(work, "design_%s.json" % tag), cfg)
    res = {}
    for case in ("case1", "case2"):
        demo = json.load(open(os.path.join(DEMO, "sweep_%s/sweep.json" % case)))
        speeds = [demo["inputs"]["airspeeds_mps"][i] for i in GRID]
        d = os.path.join(work, "sweep_%s_%s" % (tag, case))
        if not os.path.exists(os.path.join(d, "sweep.json")):
            vl.run([vsds, "sweep", "--config", cfg, "--scenario", "data/scenarios/%s.json" % case,
                    "--airspeeds", ",".join(repr(u) for u in speeds), "--rig", "sim",
                    "--duration", "60", "--taps", "1", "--onset-seeds", str(ONSET_SEEDS),
                    "--jobs", str(jobs), "--out", d] + fc.demo_tap_args(case))
        s = json.load(open(os.path.join(d, "sweep.json")))
        ideal_onset = onset(s, "ideal")[0]
        b, e = onset(s, "sim")
        ens = [r["onset"]["ensemble"] for r in s["rigs"] if r["rig"] == "sim"][0]
        c = {"onset_mps": b, "extrapolation_mps": e, "ideal_onset_mps": ideal_onset,
             "seeds": ens["found"], "seed_onsets_mps": [ch["speed_mps"] for ch in ens["chains"]],
             "onset_mean_ratio": ens["mean_mps"] / ideal_onset,
             "onset_mean_ratio_se": ens["standard_error_mps"] / ideal_onset,
             "onset_scatter_ratio": ens["scatter_mps"] / ideal_onset, "lco": {}}
        for i in LCO_GRID:
            u = demo["inputs"]["airspeeds_mps"][i]
            p, ip = point(s, "sim", u), point(s, "ideal", u)
            c["lco"]["%.3f" % u] = {
                "alpha": p["alpha_amplitude_rad"] / ip["alpha_amplitude_rad"],
                "h": p["h_amplitude_m"] / ip["h_amplitude_m"],
                "frequency": p["lco_frequency_hz"] / ip["lco_frequency_hz"]}
        res[case] = c
    return res


def main():
    vsds, work, _tmp, jobs = fc.bench_setup(__doc__, "vsds_meso_bandwidth_")
    out = {"generator": "tests/bench/meso_bandwidth_onset.py",
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"), "variants": {}}
    for tag, title, meso, gains in meso_files(work):
        out["variants"][tag] = {"title": title, "gains": gains,
                                "poles": [[z.real, z.imag] for z in poles(gains)],
                                "cases": run_variant(vsds, work, tag, meso, jobs)}
    json.dump(out, open(os.path.join(ROOT, "reports/bench/meso_bandwidth_onset.json"), "w"),
              indent=1)
    open(os.path.join(ROOT, "reports/bench/meso_bandwidth_onset.md"), "w").write(render(out))


def render(out):
    L = ["**The MESO's bandwidth against case 2's onset and the limit cycle** (issue 15), "
         "generated by `tests/bench/meso_bandwidth_onset.py` on %s; do not edit." % out["date"], "",
         "The campaign's design (fidelity design, velocity gain correction, friction feedforward) "
         "with each MESO; `vsds sweep` on the default rig beside the ideal springs at the demo's "
         "0.97 / 1.03 / 1.1 x the linear onset, the demo's tap and seed, onset bisection to 1e-3 "
         "over %d seeds (`--onset-seeds`). Onset: the seeds' mean over the ideal springs' onset, "
         "+- its standard error, and the seeds' scatter (one standard deviation), then the first "
         "seed's alone. LCO (first seed): alpha / h / frequency over the ideal springs' at 1.03 "
         "and 1.1 x. Targets: onset 0.3 %%, LCO amplitudes 2 %%, frequency 0.5 %%." % ONSET_SEEDS,
         "",
         "| MESO | slowest poles [rad/s] | case1 onset | case1 LCO 1.03 x | case1 LCO 1.1 x | "
         "case2 onset | case2 LCO 1.03 x | case2 LCO 1.1 x |", "|---|---|---|---|---|---|---|---|"]
    for v in out["variants"].values():
        p = v["poles"][0]
        row = ["%s" % v["title"], "%.0f%s" % (-p[0], " +- %.0fj" % abs(p[1]) if p[1] else "")]
        for case in ("case1", "case2"):
            c = v["cases"][case]
            row.append("%.4f +- %.4f (scatter %.4f; seed 1 %s)" % (
                c["onset_mean_ratio"], c["onset_mean_ratio_se"], c["onset_scatter_ratio"],
                "%.4f" % (c["onset_mps"] / c["ideal_onset_mps"]) if c["onset_mps"] else "-"))
            for r in c["lco"].values():
                row.append("%.3f / %.3f / %.4f" % (r["alpha"], r["h"], r["frequency"]))
        L.append("| " + " | ".join(row) + " |")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
