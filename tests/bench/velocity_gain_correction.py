#!/usr/bin/env python3
"""Issue 15: why the onset and the LCO could not both hold, and the velocity gain correction.

From the demo's artefacts (reports/demo: identified models, tuned MESO, fidelity design, the
`vsds friction` estimate friction.json), four variants of the demo's fidelity design synthesized
by `vsds synthesize`: without the velocity gain correction and without the friction feedforward
("neither"), with the correction alone (velocity_gain_correction_hz 20), with the feedforward
alone, and with both; and, as a diagnostic of the tap measurement, "both" with the pitch and
plunge restrain laws of "neither" put back (the realized-loop check of `vsds synthesize`, which
models the correction, picks a stiffer pitch restrain law for the corrected designs, and the
restrain hold before each tap's release sets the decay's initial state). For each:
  1. the linearized sampled-data loop's onset (`vsds flutter --vsds`) against the ideal springs';
  2. the realized law (`vsds fidelity`, true state) of a 6 s case-1 decay at 0.97 x and a 60 s
     case-1 limit cycle at 1.03 x the linear onset, on copies of data/rig/default.json with
     quantization and noise off and the Coulomb/Stribeck friction off ("clean rig") or on for
     plunge only ("plunge dry friction"): the cause, term by term, without noise in the fit;
  3. `vsds sweep` of both scenarios on the default rig with the demo's settings (0.8 ... 1.3 x
     the linear onset, 60 s runs, 8 taps, onset bisection to 0.2 %, seed 1) against the demo's
     ideal-spring sweep (reports/demo/sweep_case*/sweep.json, ideal columns).
Writes reports/bench/velocity_gain_correction.md and .json.

    /usr/bin/python3 tests/bench/velocity_gain_correction.py --build-dir build [--work DIR] [--jobs 2]
"""
import datetime
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import friction_compensation as fc  # noqa: E402 (bench_setup, synthesize_fidelity_variant)
import subcritical_fid as sf  # noqa: E402 (rig_variant)
import vsds_linear as vl  # noqa: E402 (run, ROOT)

ROOT = vl.ROOT
DEMO = fc.DEMO
CUTOFF_HZ = 20
KEY = "velocity_gain_correction_hz"
VARIANTS = [("neither", "neither", {}),
            ("correction", "velocity gain correction", {KEY: CUTOFF_HZ}),
            ("feedforward", "friction feedforward", {"friction_compensation": {"file": None}}),
            ("both", "both", {KEY: CUTOFF_HZ, "friction_compensation": {"file": None}})]
SWAP = ("both_restrain", "both, restrain laws of neither")
FACTORS = (0.8, 0.9, 0.97, 1.03, 1.1, 1.2, 1.3)
LCO_FACTORS = (1.03, 1.1, 1.2, 1.3)
RIGS = [("clean", "clean rig", ()), ("plunge_dry", "plunge dry friction", ("plunge_fric",))]
LAW_RUNS = ((0.97, 6.0), (1.03, 60.0))


def configs(vsds, work):
    out = {}
    for tag, _title, extra in VARIANTS:
        e = json.loads(json.dumps(extra))
        if "friction_compensation" in e:
            e["friction_compensation"]["file"] = os.path.join(DEMO, "friction.json")
        cfg = os.path.join(work, "controller_%s.json" % tag)
        if not os.path.exists(cfg):
            fc.synthesize_fidelity_variant(vsds, e, os.path.join(work, "design_%s.json" % tag),
                                           cfg, drop=(KEY, "friction_compensation"))
        out[tag] = cfg
    # The diagnostic: "both" with the restrain laws of "neither" (content hash recomputed).
    c = json.load(open(out["both"]))
    n = json.load(open(out["neither"]))
    for d in ("plunge", "pitch"):
        c["dofs"][d]["restrain"] = n["dofs"][d]["restrain"]
    out[SWAP[0]] = os.path.join(work, "controller_%s.json" % SWAP[0])
    json.dump(sf.content_hashed(c), open(out[SWAP[0]], "w"), indent=1)
    return out


def restrain_laws(cfgs):
    return {t: {d: json.load(open(c))["dofs"][d]["restrain"] for d in ("plunge", "pitch")}
            for t, c in cfgs.items()}


def linear_onsets(vsds, cfgs):
    res = {}
    for case in ("case1", "case2"):
        for tag, cfg in cfgs.items():
            if tag == SWAP[0]:
                continue
            lin = json.loads(vl.run([vsds, "flutter", "--scenario", "data/scenarios/%s.json" % case,
                                     "--vsds", cfg, "--json"]))
            res.setdefault(case, {})[tag] = lin["vsds_linear"]["onset_relative_to_ideal"]
    return res


def realized_laws(vsds, work, cfgs):
    base = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    uf = json.loads(vl.run([vsds, "flutter", "--scenario", "data/scenarios/case1.json",
                            "--json"]))["flutter_speed_mps"]
    scen = json.load(open(os.path.join(ROOT, "data/scenarios/case1.json")))
    res = {}
    for rig, _title, parts in RIGS:
        rp = os.path.join(work, "rig_%s.json" % rig)
        json.dump(sf.rig_variant(base, (0, 0, 0), parts), open(rp, "w"), indent=1)
        for f, dur in LAW_RUNS:
            sp = os.path.join(work, "case1_%g.json" % f)
            json.dump(dict(scen, airspeed_mps=f * uf), open(sp, "w"), indent=1)
            for tag, cfg in cfgs.items():
                if tag == SWAP[0]:
                    continue
                log = os.path.join(work, "law.csv")
                fj = os.path.join(work, "law_%s_%g_%s.json" % (rig, f, tag))
                if not os.path.exists(fj):
                    vl.run([vsds, "run", "--config", cfg, "--scenario", sp, "--rig", "sim",
                            "--rig-params", rp, "--duration", repr(dur), "--log", log])
                    vl.run([vsds, "fidelity", log, "--state", "true", "--out", fj])
                    os.remove(log)
                d = json.load(open(fj))["dofs"]
                res.setdefault(rig, {}).setdefault(repr(f), {})[tag] = {
                    dof: {"k0_error_percent": d[dof]["stiffness_terms"][0]["error_percent"],
                          "c_error_percent": d[dof]["damping"]["error_percent"]}
                    for dof in ("plunge", "pitch")}
    return res


def summary(path, rig):
    d = json.load(open(path))
    uf = d["linear"]["flutter_speed_mps"]
    onset = [r for r in d["rigs"] if r["rig"] == rig][0]["onset"]["bisection"]
    pts = {}
    for p in d["points"]:
        if p["rig"] == rig and not p.get("bisection"):
            pts[repr(round(p["airspeed_mps"] / uf, 3))] = p
    return onset.get("speed_mps"), pts


def sweeps(vsds, work, cfgs, jobs):
    res = {}
    for case in ("case1", "case2"):
        demo = os.path.join(DEMO, "sweep_%s/sweep.json" % case)
        ion, ipts = summary(demo, "ideal")
        uf = json.load(open(demo))["linear"]["flutter_speed_mps"]
        c = {"ideal_onset_mps": ion, "variants": {}}
        for tag, cfg in cfgs.items():
            d = os.path.join(work, "sweep_%s_%s" % (tag, case))
            if not os.path.exists(os.path.join(d, "sweep.json")):
                vl.run([vsds, "sweep", "--config", cfg, "--scenario", "data/scenarios/%s.json" % case,
                        "--airspeeds", ",".join(repr(f * uf) for f in FACTORS), "--rig", "sim",
                        "--no-ideal", "--bisection-tolerance", "0.002", "--duration", "60",
                        "--taps", "8", "--jobs", str(jobs), "--out", d] + fc.demo_tap_args(case))
            on, pts = summary(os.path.join(d, "sweep.json"), "sim")
            v = {"onset_ratio": on / ion if on else None, "modes": {}, "lco": {}}
            for f in (0.8, 0.9):
                e = pts[repr(f)].get("ensemble") or pts[repr(f)]["flutter_mode"]
                ie = ipts[repr(f)].get("ensemble") or ipts[repr(f)]["flutter_mode"]
                v["modes"][repr(f)] = {"damping_ratio": e["damping_ratio"] / ie["damping_ratio"],
                                       "frequency": e["frequency_hz"] / ie["frequency_hz"]}
            for f in LCO_FACTORS:
                p, ip = pts[repr(f)], ipts[repr(f)]
                v["lco"][repr(f)] = None if not p["lco"] else {
                    "alpha": p["alpha_amplitude_rad"] / ip["alpha_amplitude_rad"],
                    "h": p["h_amplitude_m"] / ip["h_amplitude_m"],
                    "frequency": p["lco_frequency_hz"] / ip["lco_frequency_hz"]}
            c["variants"][tag] = v
        res[case] = c
    return res


def main():
    vsds, work, _tmp, jobs = fc.bench_setup(__doc__, "vsds_velocity_gain_")
    cfgs = configs(vsds, work)
    out = {"generator": "tests/bench/velocity_gain_correction.py",
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"),
           "cutoff_hz": CUTOFF_HZ, "friction_estimate": "reports/demo/friction.json",
           "restrain_laws": restrain_laws(cfgs),
           "linear_onset_relative": linear_onsets(vsds, cfgs),
           "realized_law": realized_laws(vsds, work, cfgs),
           "sweeps": sweeps(vsds, work, cfgs, jobs)}
    json.dump(out, open(os.path.join(ROOT, "reports/bench/velocity_gain_correction.json"), "w"),
              indent=1)
    open(os.path.join(ROOT, "reports/bench/velocity_gain_correction.md"), "w").write(render(out))


def pct(x):
    return "%+.2f %%" % (100 * x)


def render(out):
    tags = [t for t, _, _ in VARIANTS]
    titles = [t for _, t, _ in VARIANTS]
    head = "| %s | " + " | ".join(titles) + " |"
    rule = "|---" * (len(tags) + 1) + "|"
    stags, stitles = tags + [SWAP[0]], titles + [SWAP[1]]
    shead = "| %s | " + " | ".join(stitles) + " |"
    srule = "|---" * (len(stags) + 1) + "|"
    L = ["**Onset and LCO together: the MESO's velocity gain and the dry friction** (issue 15), "
         "generated by `tests/bench/velocity_gain_correction.py` on %s; do not edit." % out["date"],
         "", "Variants of the demo's fidelity design: the velocity gain correction "
         "(`velocity_gain_correction_hz` %g) and the friction feedforward of the demo's `vsds "
         "friction` estimate (`reports/demo/friction.json`)." % out["cutoff_hz"], "",
         "Linearized sampled-data loop (`vsds flutter --vsds`): onset relative to the ideal "
         "springs' linear onset.", "", head % "case", rule]
    for case, r in out["linear_onset_relative"].items():
        L.append("| %s | %s |" % (case, " | ".join(pct(r[t]) for t in tags)))
    L += ["", "Realized law (`vsds fidelity`, true state) of case-1 runs on rig copies with "
          "quantization and noise off: error of the identified k0 / c against the commanded law, "
          "plunge; pitch.", "", head % "rig, airspeed", rule]
    for rig, title, _ in RIGS:
        for f, _ in LAW_RUNS:
            r = out["realized_law"][rig][repr(f)]
            L.append("| %s, %g x | %s |" % (title, f, " | ".join(
                "%+.2f / %+.2f; %+.2f / %+.2f %%" % (
                    r[t]["plunge"]["k0_error_percent"], r[t]["plunge"]["c_error_percent"],
                    r[t]["pitch"]["k0_error_percent"], r[t]["pitch"]["c_error_percent"])
                for t in tags)))
    L += ["", "`vsds sweep` on the default rig (the demo's settings), ratios to the ideal springs' "
          "sweep: bisected onset; flutter-mode damping ratio and frequency (8-tap mean) at 0.8 / "
          "0.9 x; LCO alpha / h / frequency at 1.03 ... 1.3 x the linear onset. Targets: onset "
          "0.3 %, damping 10 %, frequency 1 %, LCO amplitudes 2 %, LCO frequency 0.5 %.", ""]
    for case, c in out["sweeps"].items():
        tags = stags
        L += [shead % case, srule]
        v = c["variants"]
        L.append("| onset (ideal %.3f m/s) | %s |" % (c["ideal_onset_mps"], " | ".join(
            "%.4f" % v[t]["onset_ratio"] if v[t]["onset_ratio"] else "-" for t in tags)))
        for f in ("0.8", "0.9"):
            L.append("| damping / frequency at %s x | %s |" % (f, " | ".join(
                "%.3f / %.4f" % (v[t]["modes"][f]["damping_ratio"], v[t]["modes"][f]["frequency"])
                for t in tags)))
        for f in LCO_FACTORS:
            L.append("| LCO at %g x | %s |" % (f, " | ".join(
                "no LCO" if v[t]["lco"][repr(f)] is None else "%.4f / %.4f / %.4f" % (
                    v[t]["lco"][repr(f)]["alpha"], v[t]["lco"][repr(f)]["h"],
                    v[t]["lco"][repr(f)]["frequency"]) for t in tags)))
        L.append("")
    L += ["Restrain laws `vsds synthesize` chose (pitch k0 / c; plunge k0 / c): " + "; ".join(
        "%s %.3g / %.3g, %.4g / %.3g" % (t, r["pitch"]["stiffness_poly"][0], r["pitch"]["damping"],
                                          r["plunge"]["stiffness_poly"][0], r["plunge"]["damping"])
        for t, r in out["restrain_laws"].items()) + ".", ""]
    L += ["Reading: the MESO's in-band velocity gain 1 + p1 w^2 / p3 realizes extra damping on both "
          "DOFs at every amplitude (the clean rig's c error) and puts the linear onset above the "
          "ideal springs'; the plunge dry friction lowers the realized plunge stiffness and "
          "damping at small amplitude (its share vanishes in the limit cycle), which lowers the "
          "onset and, by lowering it, raised the LCO amplitudes that the excess damping lowers. "
          "The feedforward alone removes part of the friction's share and uncovers the excess "
          "damping (LCO low); the correction alone removes the excess damping and leaves the "
          "friction's lowering (LCO high); with both the LCO holds and the onset gap is what the "
          "feedforward leaves of the friction's share. The last column shows that the corrected "
          "designs' 0.8 x damping ratios outside 10 % are the tap measurement's, not the loop's: "
          "with the uncorrected design's restrain laws put back the same controller's taps fit "
          "as before (with the stiffer pitch restrain law two of case 1's eight taps at 0.8 x fit "
          "a damping ratio about twice the others'; why the hold before the release does that "
          "to the fit is not yet understood).", ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
