#!/usr/bin/env python3
"""Spring fidelity on perturbed rigs (issue 15's robustness study), through the CLI only.

For each rig (the default one and five that differ from it: moving inertia x0.6 and x1.6, friction
x2, an I/O delay of 2 periods, drive poles 10 % slower), the lab's workflow is re-run on that rig:
two chirps per DOF (estimation seed 1, validation seed 2), `vsds identify --input-delay auto`,
`vsds meso tune`, `vsds synthesize` of data/designs/fidelity.json on those models and that MESO,
then the demo's friction step (a 20 s case-1 run, `vsds friction` on its log, the design again
with that "friction_compensation").
The controller then runs both scenarios on that rig and the ideal springs run the same scenarios,
at 1.03, 1.05, 1.1 and 1.3 times each case's linear flutter boundary (`vsds flutter`). The onset
is extrapolated from alpha^2 at 1.03 and 1.05 (the same way on both rigs; `vsds sweep` bisects).
Writes reports/bench/fidelity_robustness.md and .json.

    python3 tests/bench/fidelity_robustness.py --build-dir build [--jobs 2] [--duration 40]
"""
import argparse
import concurrent.futures as cf
import copy
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FACTORS = (1.03, 1.05, 1.1, 1.3)


def perturbations(base):
    """{name: rig dict} of the default rig and the five perturbed ones."""
    def scaled(fn):
        r = copy.deepcopy(base)
        fn(r)
        return r

    def inertia(k):
        def f(r):
            for d in ("plunge", "pitch"):
                r[d]["moving_inertia"]["value"] *= k
        return f

    def friction(r):
        for d in ("plunge", "pitch"):
            for key in ("viscous", "coulomb", "breakaway"):
                r[d]["friction"][key]["value"] *= 2

    def delay(r):
        r["io_delay_samples"]["value"] = 2

    def slower(r):
        # A and B x0.9: G(s) = G0(s / 0.9), every pole 10 % slower at the same DC gain.
        for d in ("plunge", "pitch"):
            m = r[d]["drive_model"]
            m["A"] = [[0.9 * a for a in row] for row in m["A"]]
            m["B"] = [[0.9 * b for b in row] for row in m["B"]]

    return {"default": base, "inertia x0.6": scaled(inertia(0.6)),
            "inertia x1.6": scaled(inertia(1.6)), "friction x2": scaled(friction),
            "I/O delay 2 periods": scaled(delay), "drive poles 10 % slower": scaled(slower)}


class Cli:
    def __init__(self, build_dir):
        self.vsds = os.path.join(build_dir, "bin", "vsds")

    def __call__(self, *args):
        r = subprocess.run([self.vsds, *map(str, args)], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("vsds %s: %s" % (" ".join(map(str, args)), r.stderr.strip()))
        return r.stdout


def workflow(cli, rig_path, work):
    """Chirps, identification, MESO tuning and synthesis on one rig; returns the config path."""
    for dof in ("plunge", "pitch"):
        for seed, tag in ((1, ""), (2, "_val")):
            cli("chirp", "--rig-params", rig_path, "--dof", dof, "--seed", seed,
                "--out", f"{work}/chirp_{dof}{tag}.csv")
        cli("identify", "--log", f"{work}/chirp_{dof}.csv", "--validate",
            f"{work}/chirp_{dof}_val.csv", "--order", 2, "--input-delay", "auto", "--name", dof,
            "--out", f"{work}/model_{dof}.json")
    rig = json.load(open(rig_path))
    cli("meso", "tune", "--counts-per-rev", rig["plunge"]["encoder"]["counts_per_rev"]["value"],
        "--out", f"{work}/meso.json")
    design = json.load(open(os.path.join(ROOT, "data", "designs", "fidelity.json")))
    for dof in ("plunge", "pitch"):
        design["dofs"][dof]["model"] = f"model_{dof}.json"
    design["meso"] = {"file": "meso.json"}
    design["model_delay_includes_computation_delay"] = True
    design["restrain"]["airfoil"] = os.path.join(ROOT, "data", "scenarios", "case1.json")
    json.dump(design, open(f"{work}/design.json", "w"), indent=1)
    cli("synthesize", "--design", f"{work}/design.json", "--out", f"{work}/controller.json")
    # The demo's friction step on this rig: a 20 s case-1 run of that controller, `vsds friction`
    # on its log, the design again with the feedforward of that estimate.
    cli("run", "--rig-params", rig_path, "--config", f"{work}/controller.json", "--scenario",
        os.path.join(ROOT, "data", "scenarios", "case1.json"), "--duration", 20, "--log",
        f"{work}/friction_run.csv")
    cli("friction", "--log", f"{work}/friction_run.csv", "--plunge-model",
        f"{work}/model_plunge.json", "--pitch-model", f"{work}/model_pitch.json", "--out",
        f"{work}/friction.json")
    os.remove(f"{work}/friction_run.csv")
    design["friction_compensation"] = {"file": "friction.json"}
    json.dump(design, open(f"{work}/design_friction.json", "w"), indent=1)
    cli("synthesize", "--design", f"{work}/design_friction.json", "--out",
        f"{work}/controller_friction.json")
    return f"{work}/controller_friction.json"


def run(cli, config, rig, rig_path, case, speed, duration, work):
    """One run; returns its summary's flutter block."""
    scenario = json.load(open(os.path.join(ROOT, "data", "scenarios", f"{case}.json")))
    scenario["airspeed_mps"] = speed
    tag = f"{case}_{speed:.4f}_{rig}_{abs(hash(rig_path)) % 10**8}"
    sc_path, summary = f"{work}/sc_{tag}.json", f"{work}/summary_{tag}.json"
    json.dump(scenario, open(sc_path, "w"))
    args = ["run", "--rig", rig, "--config", config, "--scenario", sc_path, "--duration", duration,
            "--summary", summary]
    if rig == "sim":
        args += ["--rig-params", rig_path]
    cli(*args)
    return json.load(open(summary))["flutter"]


def onset(speeds, alphas):
    (v1, v2), (a1, a2) = speeds[:2], (alphas[0] ** 2, alphas[1] ** 2)
    return v1 - a1 * (v2 - v1) / (a2 - a1) if a2 > a1 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "bench", "fidelity_robustness"))
    a = ap.parse_args()
    cli = Cli(a.build_dir)
    base = json.load(open(os.path.join(ROOT, "data", "rig", "default.json")))
    boundaries = {}
    for case in ("case1", "case2"):
        f = json.loads(cli("flutter", "--scenario",
                           os.path.join(ROOT, "data", "scenarios", f"{case}.json"), "--json"))
        boundaries[case] = f["flutter_speed_mps"]
    results = {}
    with tempfile.TemporaryDirectory(prefix="vsds_robust_") as tmp, \
            cf.ThreadPoolExecutor(a.jobs) as pool:
        ideal_rig = f"{tmp}/default_rig.json"
        json.dump(base, open(ideal_rig, "w"))
        jobs = {}
        for name, rig in perturbations(base).items():
            work = f"{tmp}/{len(jobs)}"
            os.makedirs(work)
            rig_path = f"{work}/rig.json"
            json.dump(rig, open(rig_path, "w"))
            jobs[name] = (pool.submit(workflow, cli, rig_path, work), rig_path, work)
        ideal = {}
        for case, vf in boundaries.items():
            speeds = [k * vf for k in FACTORS]
            ideal[case] = (speeds, [pool.submit(run, cli, jobs["default"][0].result(), "ideal",
                                                ideal_rig, case, v, a.duration, tmp)
                                    for v in speeds])
        for name, (fut, rig_path, work) in jobs.items():
            config = fut.result()
            print(f"{name}: synthesized", file=sys.stderr)
            row = {}
            for case, (speeds, ideal_runs) in ideal.items():
                sims = [pool.submit(run, cli, config, "sim", rig_path, case, v, a.duration, work)
                        for v in speeds]
                fi = [r.result() for r in ideal_runs]
                fs = [r.result() for r in sims]
                row[case] = {
                    "speeds_mps": speeds,
                    "onset_ideal_mps": onset(speeds, [f["alpha_amplitude_rad"] for f in fi]),
                    "onset_vsds_mps": onset(speeds, [f["alpha_amplitude_rad"] for f in fs]),
                    "alpha_ratio": [s["alpha_amplitude_rad"] / i["alpha_amplitude_rad"]
                                    for s, i in zip(fs, fi)],
                    "h_ratio": [s["h_amplitude_m"] / i["h_amplitude_m"] for s, i in zip(fs, fi)],
                    "frequency_ratio": [s["frequency_hz"] / i["frequency_hz"]
                                        for s, i in zip(fs, fi)]}
            results[name] = row
            print(f"{name}: done", file=sys.stderr)
    json.dump({"factors": FACTORS, "duration_s": a.duration, "boundaries_mps": boundaries,
               "rigs": results}, open(a.out + ".json", "w"), indent=1)
    lines = ["<!-- generated by tests/bench/fidelity_robustness.py -->", "",
             "Fidelity design (data/designs/fidelity.json with the friction feedforward of each "
             "rig's own `vsds friction` estimate, as the demo) on perturbed rigs, the workflow "
             f"re-run on each; {a.duration:g} s runs, "
             f"amplitudes at {' / '.join(f'{k:g}' for k in FACTORS)} x the linear boundary "
             "(ratios to the ideal springs; onset from alpha^2 at the first two).", "",
             "| rig | case | onset VSDS / ideal [m/s] | onset error | α ratio | h ratio | "
             "frequency ratio |", "|---|---|---|---|---|---|---|"]
    for name, row in results.items():
        for case, r in row.items():
            err = 100 * (r["onset_vsds_mps"] / r["onset_ideal_mps"] - 1)
            fmt = lambda xs: " / ".join(f"{x:.3f}" for x in xs)  # noqa: E731
            lines.append(f"| {name} | {case} | {r['onset_vsds_mps']:.3f} / "
                         f"{r['onset_ideal_mps']:.3f} | {err:+.2f} % | {fmt(r['alpha_ratio'])} | "
                         f"{fmt(r['h_ratio'])} | {fmt(r['frequency_ratio'])} |")
    open(a.out + ".md", "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
