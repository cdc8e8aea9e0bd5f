#!/usr/bin/env python3
"""Issue 15: where the subcritical flutter-mode frequency and damping gap comes from.

For both scenarios and the demo's fidelity controller (reports/demo/controller_fidelity.json), at
0.8 and 0.9 x the linear ideal onset, the flutter mode's frequency and damping ratio from:
  (a) the linear `vsds flutter` of the ideal airfoil, against the ideal springs' free-decay modal
      fit (`vsds sweep --rig ideal` side): is the measurement method itself right?
  (b) the linearized sampled-data VSDS loop (`vsds flutter --vsds`, synthesis/vsds_loop.h);
  (c) `vsds sweep` on the simulated rig: the default rig, copies of data/rig/default.json with only
      ONE of its nonlinear or random parts left on (Coulomb/Stribeck friction; quantization of the
      encoders and the transducer; drive and transducer noise with the transducer bias; the
      variants of tests/bench/vsds_linear.py, which switches them off one at a time), all three
      off ("linear rig"), the default rig with another noise seed, and the default rig with a
      larger tap (the scenario's initial alpha x2 and x5, the ideal springs re-run with that tap);
      The same with one part of one DOF on (friction, encoder, transducer resolution of plunge or
      pitch). Seeds: splitmix64 streams of seeds s and s + k are the same stream k draws apart
      (sim/rig.cc seeds with s times the stream's own increment), so the extra seeds are 1e7
      apart (a shift of ~2e6 loop periods, beyond a 60 s record): mean and standard deviation
      over 5 seeds;
  (d) `vsds fidelity` on a 2.5 s run log of the default rig at 0.9 x (the decay; beyond it the
      record is residual noise): the realized k0 and c per DOF against the commanded law;
  (e) the friction feedforward (the lab's workflow of tests/bench/friction_compensation.py: a 20 s
      case-1 log, `vsds friction`, `vsds synthesize`), and, as a diagnostic oracle only, the same
      design with the rig's TRUE friction levels (data/rig/default.json) in the estimate, with the
      estimate's feedforward smoothing velocity and with the rig's own: on the rig with only the
      plunge friction on, on the default rig, and on the default rig with exact encoders
      (1e9 counts per revolution: the position a sub-count interpolation would give);
  (f) the fidelity design with the sub-count encoder estimate ("encoder_interpolation": "cell",
      data/designs/README.md) on the default rig and on the rig with only quantization on.
Sweeps: --no-bisect, 60 s runs, seed 1 unless stated, --jobs as given. In brackets: the ratio to
the ideal springs' sweep value with the same tap. Writes reports/bench/subcritical_fid.md, .json.

    /usr/bin/python3 tests/bench/subcritical_fid.py --build-dir build [--work DIR] [--jobs 2]

--work DIR keeps the rigs, scenarios and sweeps there (reused when present); without it they go
to a temporary folder that is deleted afterwards. The run log of (d) (~20 MB) is always deleted.
"""
import copy
import datetime
import hashlib
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import friction_compensation as fc  # noqa: E402 (bench_setup, the feedforward's workflow)
import vsds_linear as vl  # noqa: E402 (ROOT, run, setv)

ROOT = vl.ROOT
CONFIG = os.path.join(ROOT, "reports/demo/controller_fidelity.json")
FACTORS = (0.8, 0.9)
# Rig variants: which of (friction, quantization, noise) stay on.
VARIANTS = [("friction_only", (1, 0, 0), "friction only"),
            ("quant_only", (0, 1, 0), "quantization only"),
            ("noise_only", (0, 0, 1), "noise and bias only"),
            ("linear", (0, 0, 0), "all three off")]
TAPS = (2, 5)  # multiples of the scenario's initial alpha
FF_TITLES = {"estimate": "vsds friction estimate", "oracle": "oracle: true levels",
             "oracle_sharp": "oracle: true levels and smoothing"}
FIDELITY_S = 2.5  # the decay at 0.9 x is below the residual motion after ~3 s (modal fit window)


PARTS = [("plunge_fric", "plunge friction"), ("pitch_fric", "pitch friction"),
         ("plunge_enc", "plunge encoder"), ("pitch_enc", "pitch encoder"),
         ("plunge_tres", "plunge transducer resolution"),
         ("pitch_tres", "pitch transducer resolution")]
SEEDS = (10000001, 20000001, 30000001, 40000001)


def val(x):
    return x["value"] if isinstance(x, dict) and "value" in x else x


def rig_variant(base, on, parts=()):
    """`on`: (friction, quantization, noise) of both DOFs; `parts`: DOF_part names put back."""
    fr, qu, no = on
    r = copy.deepcopy(base)
    for d in ("plunge", "pitch"):
        c = r[d]
        if not fr and d + "_fric" not in parts:
            vl.setv(c["friction"], "coulomb", 0.0)
            vl.setv(c["friction"], "breakaway", 0.0)
        if not qu and d + "_enc" not in parts:
            vl.setv(c["encoder"], "counts_per_rev", 1e9)
        if not qu and d + "_tres" not in parts:
            vl.setv(c["transducer"], "resolution", 0.0)
        if not no:
            vl.setv(c, "input_noise_v", 0.0)
            vl.setv(c["transducer"], "noise", 0.0)
            vl.setv(c["transducer"], "bias", 0.0)
    return r


def content_hashed(doc):
    """doc with its content_hash (common/hash.h: SHA-256 of the compact sorted dump)."""
    doc = dict(doc)
    doc.pop("content_hash", None)
    dump = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    doc["content_hash"] = hashlib.sha256(dump.encode()).hexdigest()
    return doc


def feedforward_configs(vsds, work, base):
    """{tag: controller config}: the estimate's feedforward and the two oracles."""
    est = fc.estimate_friction(vsds, work)
    e = json.load(open(est))
    oracle = copy.deepcopy(e)
    for d in ("plunge", "pitch"):
        f = base[d]["friction"]
        oracle["dofs"][d].update(coulomb=val(f["coulomb"]), breakaway=val(f["breakaway"]),
                                 stribeck_velocity=val(f["stribeck_velocity"]),
                                 stribeck_resolved=True)
    sharp = copy.deepcopy(oracle)
    for d in ("plunge", "pitch"):
        sharp["dofs"][d]["feedforward_smoothing_velocity"] = val(
            base[d]["friction"]["smoothing_velocity"])
    files = {"estimate": est}
    for tag, doc in (("oracle", oracle), ("oracle_sharp", sharp)):
        files[tag] = os.path.join(work, "friction_%s.json" % tag)
        json.dump(content_hashed(doc), open(files[tag], "w"), indent=1)
    cfgs = {}
    for tag, f in files.items():
        cfgs[tag] = os.path.join(work, "controller_%s.json" % tag)
        if not os.path.exists(cfgs[tag]):
            fc.synthesize_with_feedforward(vsds, f, os.path.join(work, "design_%s.json" % tag),
                                           cfgs[tag])
    return cfgs


def modes(path):
    """{(rig, airspeed): (frequency_hz, damping_ratio, window_end_s)} of the flutter mode."""
    out = {}
    for p in json.load(open(path))["points"]:
        mf = p.get("modal_fit") or {}
        j = mf.get("flutter_mode", -1)
        if mf.get("modes") and j is not None and j >= 0:
            m = mf["modes"][j]
            out[(p["rig"], round(p["airspeed_mps"], 6))] = (m["frequency_hz"], m["damping_ratio"])
    return out


def main():
    vsds, work, _tmp, jobs = fc.bench_setup(__doc__, "vsds_subcritical_")
    run = vl.run
    base = json.load(open(os.path.join(ROOT, "data/rig/default.json")))
    rigs = {}
    for name, on, _ in VARIANTS:
        rigs[name] = os.path.join(work, "rig_%s.json" % name)
        json.dump(rig_variant(base, on), open(rigs[name], "w"), indent=1)
    out = {"generator": "tests/bench/subcritical_fid.py", "config": os.path.relpath(CONFIG, ROOT),
           "date": datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"), "cases": {}}

    for name, _ in PARTS:
        rigs[name] = os.path.join(work, "rig_%s.json" % name)
        json.dump(rig_variant(base, (0, 0, 0), (name,)), open(rigs[name], "w"), indent=1)
    fine = copy.deepcopy(base)
    for d in ("plunge", "pitch"):
        vl.setv(fine[d]["encoder"], "counts_per_rev", 1e9)
    rigs["fine_enc"] = os.path.join(work, "rig_fine_enc.json")
    json.dump(fine, open(rigs["fine_enc"], "w"), indent=1)
    cfgs = feedforward_configs(vsds, work, base)
    out["feedforward"] = {t: json.load(open(c))["dofs"]["plunge"]["friction_compensation"]
                          for t, c in cfgs.items()}
    cell_cfg = os.path.join(work, "controller_cell.json")
    if not os.path.exists(cell_cfg):
        fc.synthesize_fidelity_variant(vsds, {"encoder_interpolation": "cell"},
                                       os.path.join(work, "design_cell.json"), cell_cfg)

    def sweep(tag, scen, speeds, rig=None, ideal=False, seed=1, config=CONFIG):
        d = os.path.join(work, tag)
        if not os.path.exists(os.path.join(d, "sweep.json")):
            cmd = [vsds, "sweep", "--config", config, "--scenario", scen, "--airspeeds",
                   ",".join(repr(u) for u in speeds), "--rig", "sim", "--no-bisect", "--duration",
                   "60", "--seed", str(seed), "--jobs", str(jobs), "--out", d,
                   # one tap per sweep: the table's single-tap figures and their seed row as
                   # generated (the tap ensemble, vsds sweep --taps, is the demo campaign's)
                   "--taps", "1"]
            if rig:
                cmd += ["--rig-params", rig]
            if not ideal:
                cmd.append("--no-ideal")
            run(cmd)
        return modes(os.path.join(d, "sweep.json"))

    for case in ("case1", "case2"):
        scen = os.path.join(ROOT, "data/scenarios/%s.json" % case)
        lin = json.loads(run([vsds, "flutter", "--scenario", scen, "--vsds", CONFIG, "--json",
                              "--vsds-factors", ",".join(str(f) for f in FACTORS)]))
        uf = lin["flutter_speed_mps"]
        speeds = [f * uf for f in FACTORS]
        keys = [round(u, 6) for u in speeds]
        c = {"ideal_linear_onset_mps": uf, "rows": {}}

        def put(name, m, rig, ref):
            c["rows"][name] = [{"factor": f, "frequency_hz": m[(rig, k)][0],
                                "damping_ratio": m[(rig, k)][1],
                                "ref": None if ref is None else list(ref[("ideal", k)])}
                               for f, k in zip(FACTORS, keys)]

        for row, key in (("linear: ideal airfoil", "ideal"), ("linear: VSDS loop", "vsds")):
            c["rows"][row] = [{"factor": p["factor"], "frequency_hz": p[key]["frequency_hz"],
                               "damping_ratio": p[key]["damping_ratio"], "ref": None}
                              for p in lin["vsds_linear"]["points"]]
        m = sweep("default_%s" % case, scen, speeds, ideal=True)
        put("sweep: ideal springs", m, "ideal", m)
        put("sweep: default rig", m, "sim", m)
        put("sweep: default rig, exact encoders",
            sweep("fine_enc_%s" % case, scen, speeds, rigs["fine_enc"]), "sim", m)
        for name, _, title in VARIANTS:
            put("sweep: " + title, sweep("%s_%s" % (name, case), scen, speeds, rigs[name]), "sim", m)
        for name, title in PARTS:
            put("sweep: %s only" % title, sweep("%s_%s" % (name, case), scen, speeds, rigs[name]),
                "sim", m)
        ens = [m] + [sweep("seed%d_%s" % (sd, case), scen, speeds, seed=sd) for sd in SEEDS]
        c["seeds"] = {"seeds": [1] + list(SEEDS), "ideal": [list(m[("ideal", k)]) for k in keys],
                      "values": [[list(e[("sim", k)]) for k in keys] for e in ens]}
        for tag, cfg in cfgs.items():
            for rname, rp in (("plunge friction only", rigs["plunge_fric"]), ("default rig", None),
                              ("default rig, exact encoders", rigs["fine_enc"])):
                mf = sweep("ff_%s_%s_%s" % (tag, rname.replace(" ", "_").replace(",", ""), case),
                           scen, speeds, rp, config=cfg)
                put("feedforward (%s): %s" % (FF_TITLES[tag], rname), mf, "sim", m)
        # The sub-count encoder estimate (data/designs/README.md, "encoder_interpolation": "cell")
        # on the fidelity design, where quantization is on.
        for rname, rp in (("default rig", None), ("quantization only", rigs["quant_only"])):
            mc = sweep("cell_%s_%s" % (rname.replace(" ", "_"), case), scen, speeds, rp,
                       config=cell_cfg)
            put("sub-count estimate (cell): %s" % rname, mc, "sim", m)
        s0 = json.load(open(scen))
        for x in TAPS:
            s = copy.deepcopy(s0)
            s["initial"]["alpha_rad"] = x * s0["initial"]["alpha_rad"]
            p = os.path.join(work, "%s_tap%g.json" % (case, x))
            json.dump(s, open(p, "w"), indent=1)
            mt = sweep("tap%g_%s" % (x, case), p, speeds, ideal=True)
            put("sweep: default rig, tap x%g (alpha0 %g rad)" % (x, s["initial"]["alpha_rad"]), mt,
                "sim", mt)
        # (d) the realized law over the decay at 0.9 x.
        s = copy.deepcopy(s0)
        s["airspeed_mps"] = speeds[1]
        p = os.path.join(work, "%s_09.json" % case)
        json.dump(s, open(p, "w"), indent=1)
        log = os.path.join(work, "run09_%s.csv" % case)
        fid = os.path.join(work, "fidelity09_%s.json" % case)
        run([vsds, "run", "--config", CONFIG, "--scenario", p, "--rig", "sim", "--duration",
             str(FIDELITY_S), "--log", log])
        run([vsds, "fidelity", log, "--out", fid])
        os.remove(log)
        c["fidelity_0.9"] = json.load(open(fid))["dofs"]
        out["cases"][case] = c
    json.dump(out, open(os.path.join(ROOT, "reports/bench/subcritical_fid.json"), "w"), indent=1)
    open(os.path.join(ROOT, "reports/bench/subcritical_fid.md"), "w").write(render(out))


def render(out):
    L = ["**The subcritical flutter-mode gap, attributed** (issue 15), generated by "
         "`tests/bench/subcritical_fid.py` on %s; controller `%s`; do not edit." %
         (out["date"], out["config"]), "",
         "Flutter-mode frequency and damping ratio at 0.8 / 0.9 x the linear ideal onset. Sweeps: "
         "free-decay modal fit, 60 s runs, seed 1 unless stated; in brackets the ratio to the ideal "
         "springs' sweep with the same tap (targets: frequency within 1 %, damping within 10 %). "
         "Rig variants keep only the named part of data/rig/default.json's friction (Coulomb, "
         "Stribeck), quantization (encoders, transducer) and noise (drive, transducer, bias) on.", ""]
    for case, c in out["cases"].items():
        L += ["| %s | f at 0.8 x [Hz] | zeta at 0.8 x | f at 0.9 x [Hz] | zeta at 0.9 x |" % case,
              "|---|---|---|---|---|"]
        for name, pts in c["rows"].items():
            cells = []
            for p in pts:
                for j, k in ((0, "frequency_hz"), (1, "damping_ratio")):
                    v = p[k]
                    cells.append("%.4f (%.3f)" % (v, v / p["ref"][j]) if p["ref"] else "%.4f" % v)
            L.append("| %s | %s |" % (name, " | ".join(cells)))
        sd = c["seeds"]
        cells = []
        for i in range(len(FACTORS)):
            for j in range(2):
                v = [x[i][j] / sd["ideal"][i][j] for x in sd["values"]]
                mu = sum(v) / len(v)
                std = (sum((x - mu) ** 2 for x in v) / (len(v) - 1)) ** 0.5
                cells.append("(%.3f +- %.3f)" % (mu, std))
        L.append("| default rig, mean +- std over seeds %s | %s |" % (
            ", ".join(str(x) for x in sd["seeds"]), " | ".join(cells)))
        L += ["", "`vsds fidelity` of a %g s %s run at 0.9 x on the default rig (true state):" %
              (FIDELITY_S, case), "",
              "| DOF | k0 (commanded) | c (commanded) | fit % | phase at the dominant frequency "
              "(law) |", "|---|---|---|---|---|"]
        for d, f in c["fidelity_0.9"].items():
            k = f["stiffness_terms"][0]
            L.append("| %s | %.4g +- %.2g (%.4g, %+.1f %%) | %.4g +- %.2g (%.4g, %+.1f %%) | %.1f | "
                     "%.1f deg at %.3g Hz (%.1f deg) |" % (
                         d, k["identified"], k["std"], k["commanded"], k["error_percent"],
                         f["damping"]["identified"], f["damping"]["std"], f["damping"]["commanded"],
                         f["damping"]["error_percent"], f["fit_percent"],
                         f["displacement_to_force_phase_deg"], f["dominant_frequency_hz"],
                         f["law_phase_deg"]))
        L.append("")
    L += ["Reading: the measurement (ideal springs' fit against the linear prediction) and the "
          "linear design (linearized loop; rig with friction, quantization and noise off) both "
          "agree with the ideal airfoil, and the gap shrinks as the tap grows: it is a "
          "small-amplitude effect of the rig's nonlinear parts, not inertia through |S| or a "
          "drive lag. The single parts that move the frequency most are the plunge friction "
          "(the force loop leaves a residual of the Coulomb/Stribeck force, many times the "
          "plunge spring force at the tap's plunge amplitude) and the pitch encoder's "
          "quantization; the frequency deficit is systematic across seeds, the damping ratio "
          "of one tap scatters by several percent. The feedforward closes the plunge friction's "
          "share only with the true levels and smoothing AND exact encoders: with the encoders' "
          "counts the sharper feedforward rides on the observer's count noise and helps nothing; "
          "with the `vsds friction` estimate (Stribeck hump not resolved on plunge, smoothing "
          "from the observer's velocity noise) the case-2 frequency stays outside 1 %.", ""]
    L += ["Plunge feedforward of (e) (`vsds synthesize`; the rig's truth: Coulomb 0.8 N, breakaway "
          "1.2 N, Stribeck velocity 0.01 m/s, smoothing 0.0005 m/s):", "",
          "| feedforward | Coulomb | breakaway | Stribeck velocity | smoothing velocity |",
          "|---|---|---|---|---|"]
    for tag, f in out["feedforward"].items():
        L.append("| %s | %.4g | %.4g | %.3g | %.3g |" % (FF_TITLES[tag], f["coulomb"],
                                                         f["breakaway"], f["stribeck_velocity"],
                                                         f["smoothing_velocity"]))
    L.append("")
    return "\n".join(L)


if __name__ == "__main__":
    main()
