#!/usr/bin/env python3
"""The small-amplitude fidelity gap of issue 15, explained with the linearized VSDS loop.

Compares, for both scenarios and the controller of the demo's campaign
(reports/demo/controller_fidelity_friction.json: the fidelity design with the friction feedforward):
  * the ideal springs, linear (`vsds flutter`: onset, flutter-mode damping and frequency);
  * the linearized sampled-data VSDS loop on the default rig (`vsds flutter --vsds`,
    synthesis/vsds_loop.h);
  * `vsds sweep` measurements on the simulated rig: the demo's own sweeps (reports/demo/sweep_case*,
    ideal springs and the default rig), and targeted sweeps on copies of data/rig/default.json with
    one nonlinear or random part removed at a time: Coulomb/Stribeck friction (the viscous part
    stays), quantization (encoder 1e9 counts/rev, transducer resolution 0), noise (drive and
    transducer noise and the transducer bias 0), and all three ("linear rig").
Sweeps: airspeeds 0.8, 0.9, 0.97, 1.03 x the linear ideal onset, 60 s runs, onset bisection to 0.2 %,
seed 1 (as the demo's), and on every variant the tap `vsds sweep` sizes to the default rig's encoders (32 counts),
so a variant with other encoders gets the same physical tap. Writes reports/bench/vsds_linear.md and .json.

    python3 tests/bench/vsds_linear.py --build-dir build [--sweeps DIR] [--jobs 2]

--sweeps DIR reuses sweeps already in DIR/sweep_<variant>_case<N>/sweep.json (runs the missing ones
there); without it they run in a temporary folder that is deleted afterwards.
"""
import argparse
import copy
import datetime
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = "reports/demo/controller_fidelity_friction.json"
FACTORS = (0.8, 0.9, 0.97)
SWEEP_FACTORS = (0.8, 0.9, 0.97, 1.03)
TAP_COUNTS = 32  # vsds sweep's default --tap-counts (SweepOptions::tap_counts)
VARIANTS = ("nofriction", "noquant", "nonoise", "linear", "plunge10x", "pitch10x")
TITLES = {"nofriction": "no Coulomb/Stribeck", "noquant": "no quantization",
          "nonoise": "no noise", "linear": "all three off",
          "plunge10x": "plunge encoder 10x finer", "pitch10x": "pitch encoder 10x finer"}


def setv(node, key, value):
    if isinstance(node[key], dict) and "value" in node[key]:
        node[key]["value"] = value
    else:
        node[key] = value


def variant(base, name):
    r = copy.deepcopy(base)
    for d in ("plunge", "pitch"):
        c = r[d]
        if name in ("nofriction", "linear"):
            setv(c["friction"], "coulomb", 0.0)
            setv(c["friction"], "breakaway", 0.0)
        if name in ("noquant", "linear"):
            setv(c["encoder"], "counts_per_rev", 1e9)
            setv(c["transducer"], "resolution", 0.0)
        if name in ("nonoise", "linear"):
            setv(c, "input_noise_v", 0.0)
            setv(c["transducer"], "noise", 0.0)
            setv(c["transducer"], "bias", 0.0)
    if name in ("plunge10x", "pitch10x"):
        setv(r[name[:-3]]["encoder"], "counts_per_rev", 1e5)
    r["name"] = "default-" + name
    return r


def q_per_count(rig, dof):
    e = rig[dof]["encoder"]
    val = lambda k: e[k]["value"] if isinstance(e[k], dict) else e[k]
    return val("travel_per_motor_rev") / val("counts_per_rev")


def default_rig_tap(scen_path, base, out_path):
    """The scenario with the tap `vsds sweep` gives it on the default rig (TAP_COUNTS of that rig's
    encoders, SizeTapToEncoders in src/campaign/sweep.cc), for runs with --tap-counts 0: every
    variant then gets the same physical tap, not one sized to its own (changed) encoders."""
    s = json.load(open(os.path.join(ROOT, scen_path)))
    x0 = s["initial"]
    counts = max(abs(x0.get("h_m", 0.0)) / q_per_count(base, "plunge"),
                 abs(x0.get("alpha_rad", 0.0)) / q_per_count(base, "pitch"))
    for k in ("h_m", "alpha_rad", "h_dot_m_s", "alpha_dot_rad_s"):
        if k in x0:
            x0[k] *= TAP_COUNTS / counts
    json.dump(s, open(out_path, "w"), indent=1)
    return out_path


def run(cmd):
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr))
    return p.stdout


def sweep_summary(path, rig):
    d = json.load(open(path))
    onset = [r["onset"] for r in d["rigs"] if r["rig"] == rig][0]["bisection"]
    pts = {}
    for p in d["points"]:
        if p["rig"] != rig or p.get("bisection"):
            continue
        mf = p.get("modal_fit") or {}
        j = mf.get("flutter_mode", -1)
        if mf.get("modes") and j is not None and j >= 0:
            m = mf["modes"][j]
            pts[round(p["airspeed_mps"], 6)] = (m["damping_ratio"], m["frequency_hz"])
    return {"onset_mps": onset.get("speed_mps") if onset.get("found") else None, "points": pts}


def at(summary, u):
    for k, v in summary["points"].items():
        if abs(k - u) <= 1e-6 * u:
            return v
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default="build")
    ap.add_argument("--sweeps", default="")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    vsds = os.path.join(ROOT, a.build_dir, "bin", "vsds")
    tmp = tempfile.TemporaryDirectory(prefix="vsds_linear_")
    sweeps = a.sweeps or tmp.name
    os.makedirs(sweeps, exist_ok=True)
    base = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    out = {"generator": "tests/bench/vsds_linear.py", "config": CONFIG,
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"), "cases": {}}
    for case in ("case1", "case2"):
        scen = "data/scenarios/%s.json" % case
        lin = json.loads(run([vsds, "flutter", "--scenario", scen, "--vsds", CONFIG, "--json",
                              "--vsds-factors", ",".join(str(f) for f in SWEEP_FACTORS)]))
        uf = lin["flutter_speed_mps"]
        speeds = [f * uf for f in SWEEP_FACTORS]
        demo = os.path.join(ROOT, "reports/demo/sweep_%s/sweep.json" % case)
        c = {"ideal_linear_onset_mps": uf, "vsds_linear": lin["vsds_linear"],
             "ideal_sweep": sweep_summary(demo, "ideal"), "default_sweep": sweep_summary(demo, "sim")}
        tapped = default_rig_tap(scen, base, os.path.join(sweeps, "%s_default_tap.json" % case))
        for v in VARIANTS:
            d = os.path.join(sweeps, "sweep_%s_%s" % (v, case))
            if not os.path.exists(os.path.join(d, "sweep.json")):
                rig = os.path.join(sweeps, "rig_%s.json" % v)
                json.dump(variant(base, v), open(rig, "w"), indent=1)
                run([vsds, "sweep", "--config", CONFIG, "--scenario", tapped, "--tap-counts", "0",
                     "--airspeeds",
                     ",".join(repr(u) for u in speeds), "--rig", "sim", "--rig-params", rig,
                     "--no-ideal", "--bisection-tolerance", "0.002", "--duration", "60",
                     "--taps", "1", "--jobs", str(a.jobs), "--out", d])
            c[v] = sweep_summary(os.path.join(d, "sweep.json"), "sim")
        out["cases"][case] = c
    json.dump(out, open(os.path.join(ROOT, "reports/bench/vsds_linear.json"), "w"), indent=1,
              default=str)
    open(os.path.join(ROOT, "reports/bench/vsds_linear.md"), "w").write(render(out))


def render(out):
    cols = ["ideal springs, linear", "VSDS, linear loop", "sweep: ideal springs",
            "sweep: default rig"] + ["sweep: " + TITLES[v] for v in VARIANTS]
    lines = ["**Linearized VSDS loop vs `vsds sweep`** (issue 15), generated by "
             "`tests/bench/vsds_linear.py` on %s; controller `%s`; do not edit." %
             (out["date"], out["config"]), "",
             "Onset: bisection on the LCO criterion (sweeps, 0.2 % bracket) or the linear boundary; "
             "in brackets relative to the ideal springs' sweep onset. Damping ratio and frequency of "
             "the flutter mode at 0.8 / 0.9 / 0.97 x the linear ideal onset (sweeps: free-decay modal "
             "fit; in brackets the ratio to the ideal springs' sweep value).", ""]
    for case, c in out["cases"].items():
        uf = c["ideal_linear_onset_mps"]
        ref_on = c["ideal_sweep"]["onset_mps"]
        lines += ["| %s | %s |" % (case, " | ".join(cols)), "|---" * (len(cols) + 1) + "|"]
        vl = c["vsds_linear"]
        srcs = [None, None, c["ideal_sweep"], c["default_sweep"]] + [c[v] for v in VARIANTS]

        def onset_cell(i, s):
            u = uf if i == 0 else vl["onset_speed_mps"] if i == 1 else s["onset_mps"]
            if u is None:
                return "-"
            return "%.3f (%+.2f %%)" % (u, 100 * (u / ref_on - 1)) if ref_on else "%.3f" % u

        lines.append("| onset [m/s] | " + " | ".join(onset_cell(i, s) for i, s in enumerate(srcs))
                     + " |")
        for k, name in ((0, "damping ratio"), (1, "frequency [Hz]")):
            for f in FACTORS:
                u = f * uf
                ideal = at(c["ideal_sweep"], u)
                cells = []
                for i, s in enumerate(srcs):
                    if i < 2:
                        q = [p for p in vl["points"] if abs(p["factor"] - f) < 1e-9][0]
                        v = q["ideal" if i == 0 else "vsds"]["damping_ratio" if k == 0 else
                                                             "frequency_hz"]
                    else:
                        m = at(s, u)
                        v = m[k] if m else None
                    if v is None:
                        cells.append("-")
                    elif ideal:
                        cells.append(("%.4f" if k == 0 else "%.4f") % v + " (%.3f)" % (v / ideal[k]))
                    else:
                        cells.append("%.4f" % v)
                lines.append("| %s at %.2f x | %s |" % (name, f, " | ".join(cells)))
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
