#!/usr/bin/env python3
"""Issue 15: the force loop's friction feedforward, measured against the ideal springs.

The lab's workflow on the default simulated rig, from the demo's artefacts (reports/demo):
  1. a 20 s case-1 run of the demo's fidelity controller (controller_fidelity.json), logged;
  2. `vsds friction` on that log with the demo's identified drive models (the estimate is checked
     against data/rig/default.json's true friction in the table below, never used from it);
  3. `vsds synthesize` of the demo's fidelity design plus "friction_compensation": that estimate;
  4. `vsds sweep` (the settings of tests/bench/vsds_linear.py: 0.8, 0.9, 0.97, 1.03 x the linear
     ideal onset, 60 s runs, onset bisection to 0.2 %, seed 1) of both scenarios with the
     feedforward on the default rig, and, for robustness, on copies of the rig with its friction
     (viscous, Coulomb, breakaway) x0.7 and x1.3 (the feedforward over- and under-estimating it
     by 30 %), each beside the same rig without the feedforward.
The ideal springs and the default rig without the feedforward are the demo's own sweeps
(reports/demo/sweep_case*). "Residual" is the RMS motion the sweep measures below flutter
(no LCO): hunting or a limit cycle at rest would show there. "LCO" rows: the limit-cycle
amplitudes at 1.03 x (in brackets the ratio to the ideal springs').
Writes reports/bench/friction_compensation.md and .json.

    /usr/bin/python3 tests/bench/friction_compensation.py --build-dir build [--work DIR] [--jobs 2]

--work DIR keeps the log, estimate, configs and sweeps in DIR (reused when present); without it
they go to a temporary folder that is deleted afterwards.
"""
import argparse
import copy
import datetime
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vsds_linear as vl  # noqa: E402 (sweep_summary, at, setv, run, SWEEP_FACTORS)

ROOT = vl.ROOT
DEMO = os.path.join(ROOT, "reports/demo")
CONFIG = os.path.join(DEMO, "controller_fidelity.json")
SCALES = (0.7, 1.3)


def scaled_rig(base, s):
    r = copy.deepcopy(base)
    for d in ("plunge", "pitch"):
        f = r[d]["friction"]
        for k in ("viscous", "coulomb", "breakaway"):
            v = f[k]["value"] if isinstance(f[k], dict) else f[k]
            vl.setv(f, k, v * s)
    r["name"] = "default-friction-x%g" % s
    return r


def point(path, rig, u, keys):
    """keys (h, alpha) of the sweep's non-bisection point at airspeed u, with its LCO flag."""
    for p in json.load(open(path))["points"]:
        if p["rig"] == rig and not p.get("bisection") and abs(p["airspeed_mps"] - u) <= 1e-6 * u:
            return {"h_m": p.get(keys[0]), "alpha_rad": p.get(keys[1]), "lco": p.get("lco")}
    return None


LCO_KEYS = ("h_amplitude_m", "alpha_amplitude_rad")
RESIDUAL_KEYS = ("residual_h_rms_m", "residual_alpha_rms_rad")


def bench_setup(doc, prefix):
    """(vsds binary, work folder, its TemporaryDirectory or None, jobs) from the command line
    (--build-dir, --work, --jobs) of a benchmark script with docstring `doc`."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--build-dir", default="build")
    ap.add_argument("--work", default="")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    tmp = None if a.work else tempfile.TemporaryDirectory(prefix=prefix)
    work = os.path.abspath(a.work) if a.work else tmp.name
    os.makedirs(work, exist_ok=True)
    return os.path.join(ROOT, a.build_dir, "bin", "vsds"), work, tmp, a.jobs


def demo_tap_args(case):
    """`vsds sweep` arguments for the tap of the demo's sweep of `case` (its inputs' tap_counts;
    a sweep from before `--tap-counts` used the scenario's tap, 0), so that a bench's sweeps
    compare with the demo's ideal-spring columns at the same tap."""
    inputs = json.load(open(os.path.join(DEMO, "sweep_%s/sweep.json" % case)))["inputs"]
    return ["--tap-counts", repr(inputs.get("tap_counts", 0))]


def estimate_friction(vsds, work):
    """Steps 1-2: the 20 s case-1 log and its `vsds friction` estimate (work/friction.json)."""
    est = os.path.join(work, "friction.json")
    if not os.path.exists(est):
        log = os.path.join(work, "run_case1.csv")
        vl.run([vsds, "run", "--config", CONFIG, "--scenario", "data/scenarios/case1.json",
                "--rig", "sim", "--duration", "20", "--log", log])
        vl.run([vsds, "friction", "--log", log, "--plunge-model", DEMO + "/model_plunge.json",
                "--pitch-model", DEMO + "/model_pitch.json", "--out", est])
        os.remove(log)  # ~90 MB
    return est


def synthesize_fidelity_variant(vsds, extra, design_path, config_path, drop=()):
    """The demo's fidelity design (its paths made absolute) with the top-level keys `drop` removed
    and `extra` set, written to design_path and synthesized to config_path."""
    design = json.load(open(os.path.join(DEMO, "design_fidelity.json")))
    for k in drop:
        design.pop(k, None)
    for d in ("plunge", "pitch"):
        design["dofs"][d]["model"] = os.path.join(DEMO, design["dofs"][d]["model"])
    design["meso"]["file"] = os.path.join(DEMO, design["meso"]["file"])
    design["restrain"]["airfoil"] = os.path.normpath(os.path.join(DEMO, design["restrain"]["airfoil"]))
    design.update(extra)
    json.dump(design, open(design_path, "w"), indent=1)
    vl.run([vsds, "synthesize", "--design", design_path, "--out", config_path])


def synthesize_with_feedforward(vsds, friction_file, design_path, config_path):
    """Step 3: the demo's fidelity design with the feedforward of `friction_file`."""
    synthesize_fidelity_variant(vsds, {"friction_compensation": {"file": friction_file}},
                                design_path, config_path)


def main():
    vsds, work, _tmp, jobs = bench_setup(__doc__, "vsds_friction_")
    run = vl.run

    # 1-2. The log and the estimate.
    est = estimate_friction(vsds, work)
    # 3. The design with the feedforward.
    cfg = os.path.join(work, "controller_friction.json")
    synthesize_with_feedforward(vsds, est, os.path.join(work, "design_friction.json"), cfg)

    base = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    rigs = {"default": None}
    for s in SCALES:
        p = os.path.join(work, "rig_x%g.json" % s)
        json.dump(scaled_rig(base, s), open(p, "w"), indent=1)
        rigs["x%g" % s] = p
    estimate = json.load(open(est))
    out = {"generator": "tests/bench/friction_compensation.py",
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
           "estimate": estimate["dofs"], "truth": {d: {k: (v["value"] if isinstance(v, dict) else v)
                                                        for k, v in base[d]["friction"].items()}
                                                    for d in ("plunge", "pitch")},
           "feedforward": {d: json.load(open(cfg))["dofs"][d].get("friction_compensation")
                           for d in ("plunge", "pitch")},
           "cases": {}}
    for case in ("case1", "case2"):
        scen = "data/scenarios/%s.json" % case
        uf = json.loads(run([vsds, "flutter", "--scenario", scen, "--json"]))["flutter_speed_mps"]
        speeds = [f * uf for f in vl.SWEEP_FACTORS]
        demo = os.path.join(DEMO, "sweep_%s/sweep.json" % case)
        cols = {"ideal": (demo, "ideal"), "before": (demo, "sim")}
        for rig, rp in rigs.items():
            for tag, c in (("ff", cfg), ("none", CONFIG)):
                if rig == "default" and tag == "none":
                    continue
                d = os.path.join(work, "sweep_%s_%s_%s" % (rig, tag, case))
                if not os.path.exists(os.path.join(d, "sweep.json")):
                    cmd = [vsds, "sweep", "--config", c, "--scenario", scen, "--airspeeds",
                           ",".join(repr(u) for u in speeds), "--rig", "sim", "--no-ideal",
                           "--bisection-tolerance", "0.002", "--duration", "60", "--taps", "1",
                           "--jobs", str(jobs), "--out", d] + demo_tap_args(case)
                    if rp:
                        cmd += ["--rig-params", rp]
                    run(cmd)
                cols["%s_%s" % (rig, tag)] = (os.path.join(d, "sweep.json"), "sim")
        c = {"ideal_linear_onset_mps": uf, "columns": {}}
        for k, (path, rig) in cols.items():
            s = vl.sweep_summary(path, rig)
            s["residual"] = {repr(f): point(path, rig, f * uf, RESIDUAL_KEYS) for f in vl.FACTORS}
            s["points"] = {repr(u): v for u, v in s["points"].items()}
            s["lco_above"] = point(path, rig, vl.SWEEP_FACTORS[-1] * uf, LCO_KEYS)
            c["columns"][k] = s
        out["cases"][case] = c
    json.dump(out, open(os.path.join(ROOT, "reports/bench/friction_compensation.json"), "w"),
              indent=1, default=str)
    open(os.path.join(ROOT, "reports/bench/friction_compensation.md"), "w").write(render(out))


TITLES = [("ideal", "ideal springs"), ("before", "default rig, no feedforward"),
          ("default_ff", "default rig, feedforward"),
          ("x0.7_none", "friction x0.7, none"), ("x0.7_ff", "friction x0.7, feedforward"),
          ("x1.3_none", "friction x1.3, none"), ("x1.3_ff", "friction x1.3, feedforward")]


def render(out):
    L = ["**Friction feedforward in the force loop** (issue 15), generated by "
         "`tests/bench/friction_compensation.py` on %s; do not edit." % out["date"], "",
         "Estimate (`vsds friction`, one 20 s case-1 log of the demo's fidelity controller, the "
         "demo's identified drive models) against the simulated rig's true friction "
         "(data/rig/default.json), and the feedforward `vsds synthesize` made of it:", "",
         "| DOF | Coulomb (true) | breakaway (true) | Stribeck velocity (true) | viscous (true) | "
         "observer velocity error RMS | feedforward smoothing velocity | largest feedforward [V] |",
         "|---|---|---|---|---|---|---|---|"]
    for d in ("plunge", "pitch"):
        e, t, ff = out["estimate"][d], out["truth"][d], out["feedforward"][d]
        L.append("| %s | %.4g (%.4g) | %.4g (%.4g)%s | %.3g (%.3g) | %.3g (%.3g) | %.3g | %.3g | %.3g |" % (
            d, e["coulomb"], t["coulomb"], e["breakaway"], t["breakaway"],
            "" if e["stribeck_resolved"] else " not resolved", e["stribeck_velocity"],
            t["stribeck_velocity"], e["viscous"], t["viscous"], e["observer_velocity_error_rms"],
            ff["smoothing_velocity"], ff["max_voltage_v"]))
    L += ["", "Sweeps: onset by bisection on the LCO criterion (0.2 % bracket), in brackets "
          "relative to the ideal springs' sweep onset; flutter-mode damping ratio and frequency at "
          "0.8 / 0.9 / 0.97 x the linear ideal onset (free-decay modal fit; in brackets the ratio "
          "to the ideal springs'); residual plunge / pitch RMS motion below flutter; LCO amplitudes at "
          "1.03 x.", ""]
    for case, c in out["cases"].items():
        uf = c["ideal_linear_onset_mps"]
        cols = [k for k, _ in TITLES if k in c["columns"]]
        L += ["| %s | %s |" % (case, " | ".join(t for k, t in TITLES if k in cols)),
              "|---" * (len(cols) + 1) + "|"]
        ideal = c["columns"]["ideal"]
        ref = ideal["onset_mps"]

        def onset(k):
            u = c["columns"][k]["onset_mps"]
            return "-" if u is None else "%.3f (%+.2f %%)" % (u, 100 * (u / ref - 1))
        L.append("| onset [m/s] | " + " | ".join(onset(k) for k in cols) + " |")
        for j, name in ((0, "damping ratio"), (1, "frequency [Hz]")):
            for f in vl.FACTORS:
                u = f * uf
                cells = []
                iv = at(ideal, u)
                for k in cols:
                    m = at(c["columns"][k], u)
                    cells.append("-" if not m else "%.4f (%.3f)" % (m[j], m[j] / iv[j]) if iv
                                 else "%.4f" % m[j])
                L.append("| %s at %.2f x | %s |" % (name, f, " | ".join(cells)))
        for f in vl.FACTORS:
            cells = []
            for k in cols:
                r = c["columns"][k]["residual"].get(repr(f))
                cells.append("-" if not r or r["h_m"] is None else "%.2g m / %.2g rad%s" % (
                    r["h_m"], r["alpha_rad"], " LCO" if r["lco"] else ""))
            L.append("| residual at %.2f x | %s |" % (f, " | ".join(cells)))
        il = c["columns"]["ideal"].get("lco_above")
        for key, name in (("h_m", "LCO h"), ("alpha_rad", "LCO alpha")):
            cells = []
            for k in cols:
                m = c["columns"][k].get("lco_above")
                ok = m and m[key] is not None and il and il[key]
                cells.append("%.4g (%.3f)" % (m[key], m[key] / il[key]) if ok else "-")
            L.append("| %s at %.2f x | %s |" % (name, vl.SWEEP_FACTORS[-1], " | ".join(cells)))
        L.append("")
    return "\n".join(L)


def at(summary, u):
    for k, v in summary["points"].items():
        if abs(float(k) - u) <= 1e-6 * u:
            return v
    return None


if __name__ == "__main__":
    main()
