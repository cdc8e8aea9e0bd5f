#!/usr/bin/env python3
"""The two design studies of data/designs/README.md, re-run through the CLI on the demo's artifacts.

1. Weights (how tuned.json was chosen): variants of data/designs/tuned.json's LQI integral weight,
   Kalman process noise, pitch output weight and UIE state weight, each synthesized on the demo's
   identified models and tuned MESO (reports/demo/model_*.json, meso.json) as the demo does, then
   `vsds run --rig sim` under UIE-LQG and standard LQG on both scenarios, against `--rig ideal`
   (60 s, seed 1, LCO metrics over the last quarter). Plus data/designs/default.json as it is (the
   source's printed drive models and hand-tuned MESO), 30 s.
2. Fidelity (how fidelity.json and the MESO's gain bound were chosen): tuned.json and fidelity.json
   with the MESO tuned without a gain bound, with a 1 % bound and with the default 0.5 %, at 1.03,
   1.05, 1.1 and 1.3 times each case's linear flutter boundary (40 s), the onset extrapolated from
   alpha^2 at 1.03 and 1.05 the same way on both rigs (tests/bench/fidelity_robustness.py's
   `onset`; `vsds sweep` bisects it properly).
Writes reports/bench/design_studies.json, and from it design_weights.md and design_fidelity.md
(data/designs/README.md embeds them).

    python3 tests/bench/design_studies.py --build-dir build [--jobs 2]
"""
import argparse
import concurrent.futures as cf
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fidelity_robustness import FACTORS, Cli, onset, run  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEMO = os.path.join(ROOT, "reports", "demo")
DOFS = ("plunge", "pitch")
CASES = ("case1", "case2")
# "Without the gain bound": the largest bound `vsds meso tune` accepts (it must be below 100 %),
# a |gain - 1| no MESO in the search box comes near at 2-3 Hz.
NO_GAIN_BOUND_PERCENT = 99


def design_file(source, meso, work, edit=None):
    """data/designs/<source> on the demo's models and `meso`, as the demo writes it; returns it."""
    d = json.load(open(os.path.join(ROOT, "data", "designs", source)))
    for dof in DOFS:
        d["dofs"][dof]["model"] = os.path.join(DEMO, f"model_{dof}.json")
    d["rate_hz"] = 10000
    d["meso"] = {"file": meso}
    d["model_delay_includes_computation_delay"] = True
    d["restrain"]["airfoil"] = os.path.join(ROOT, "data", "scenarios", "case1.json")
    if edit:
        edit(d)
    return d


def synthesize(cli, design, work, name):
    path = f"{work}/design_{name}.json"
    json.dump(design, open(path, "w"), indent=1)
    cli("synthesize", "--design", path, "--out", f"{work}/controller_{name}.json")
    return f"{work}/controller_{name}.json"


def run_summary(cli, config, rig, case, speed, duration, work, controller="uie-lqg"):
    """One run's whole summary (flutter block and per-DOF tracking)."""
    scenario = json.load(open(os.path.join(ROOT, "data", "scenarios", f"{case}.json")))
    if speed is not None:
        scenario["airspeed_mps"] = speed
    tag = f"{os.path.basename(config)}_{case}_{rig}_{controller}_{speed}"
    sc_path, summary = f"{work}/sc_{tag}.json", f"{work}/summary_{tag}.json"
    json.dump(scenario, open(sc_path, "w"))
    cli("run", "--rig", rig, "--config", config, "--scenario", sc_path, "--duration", duration,
        "--controller", controller, "--seed", 1, "--summary", summary)
    return json.load(open(summary))


def weight_variants():
    """[(label, edit of tuned.json)] of the weight study, tuned.json itself third."""
    def weights(integral=None, process=None, pitch_output=None, pitch_integral=None,
                uie_state=None):
        def edit(d):
            for dof in DOFS:
                if integral is not None:
                    d["dofs"][dof]["lqi"]["integral_weight"] = integral
                if process is not None:
                    d["dofs"][dof]["kalman"]["process_noise"] = process
                if uie_state is not None:
                    d["dofs"][dof]["uie"]["state_weight"] = uie_state
            if pitch_output is not None:
                d["dofs"]["pitch"]["lqi"]["output_weight"] = pitch_output
            if pitch_integral is not None:
                d["dofs"]["pitch"]["lqi"]["integral_weight"] = pitch_integral
        return edit
    return [
        ("source: integral 10, process noise 100, pitch output 0.1", weights(10, 100, 0.1)),
        ("integral 100, process noise 1, pitch output 0.1", weights(pitch_output=0.1)),
        ("**integral 100, process noise 1, pitch output 10 (`tuned.json`)**", weights()),
        ("same, pitch integral 1000 instead of output 10",
         weights(pitch_output=0.1, pitch_integral=1000)),
        ("same as `tuned.json` but integral 10", weights(integral=10)),
        ("integral 100, process noise 1, pitch output 0.1, UIE state weight 1e7",
         weights(pitch_output=0.1, uie_state=1e7)),
    ]


def weight_study(cli, pool, work):
    meso = os.path.join(DEMO, "meso.json")
    configs = {label: pool.submit(synthesize, cli, design_file("tuned.json", meso, work, edit),
                                  work, f"w{i}")
               for i, (label, edit) in enumerate(weight_variants())}
    first = next(iter(configs.values())).result()
    ideal = {c: pool.submit(run_summary, cli, first, "ideal", c, None, 60, work) for c in CASES}
    runs = {label: {(c, k): pool.submit(run_summary, cli, f.result(), "sim", c, None, 60, work, k)
                    for c in CASES for k in ("uie-lqg", "lqg")}
            for label, f in configs.items()}
    rows = []
    for label, r in runs.items():
        row = {"design": label}
        for c in CASES:
            i = ideal[c].result()
            u, q = r[(c, "uie-lqg")].result(), r[(c, "lqg")].result()
            row[c] = {
                "alpha_ratio": u["flutter"]["alpha_amplitude_rad"] /
                i["flutter"]["alpha_amplitude_rad"],
                "h_ratio": u["flutter"]["h_amplitude_m"] / i["flutter"]["h_amplitude_m"],
                "frequency_hz": u["flutter"]["frequency_hz"],
                "ideal_frequency_hz": i["flutter"]["frequency_hz"],
                "pitch_nrmse_percent": u["dofs"]["pitch"]["tracking_nrmse_percent"],
                "lag_deg": [u["dofs"][d]["phase_lag_deg"] for d in DOFS],
                "lqg_lco": q["flutter"]["lco"],
                "lqg_alpha_ratio": q["flutter"]["alpha_amplitude_rad"] /
                i["flutter"]["alpha_amplitude_rad"]}
        rows.append(row)
    # default.json as it is: the printed drive models, the hand-tuned MESO, case 1's law.
    src = json.load(open(os.path.join(ROOT, "data", "designs", "default.json")))
    for dof in DOFS:
        src["dofs"][dof]["model"] = os.path.join(ROOT, "data", "designs",
                                                 src["dofs"][dof]["model"])
    if "restrain" in src and "airfoil" in src["restrain"]:
        src["restrain"]["airfoil"] = os.path.join(ROOT, "data", "scenarios", "case1.json")
    default_run = run_summary(cli, synthesize(cli, src, work, "default"), "sim", "case1", None,
                              30, work)
    default = {"lco": default_run["flutter"]["lco"],
               "alpha_amplitude_rad": default_run["flutter"]["alpha_amplitude_rad"],
               "nrmse_percent": [default_run["dofs"][d]["tracking_nrmse_percent"] for d in DOFS]}
    return {"rows": rows, "default_json_case1_30s": default}


def fidelity_study(cli, pool, work, boundaries):
    mesos = {}
    for tag, bound in (("no gain bound", NO_GAIN_BOUND_PERCENT), ("gain bound 1 %", 1.0),
                       ("gain bound 0.5 %, the default", None)):
        path = f"{work}/meso_{len(mesos)}.json"
        args = ["meso", "tune", "--out", path]
        if bound is not None:
            args += ["--max-gain-error-percent", bound]
        mesos[tag] = pool.submit(cli, *args), path
    designs = [("`tuned.json` (MESO without the gain bound)", "tuned.json", "no gain bound"),
               ("`fidelity.json` (MESO without the gain bound)", "fidelity.json", "no gain bound"),
               ("`fidelity.json` (MESO gain bound 1 %)", "fidelity.json", "gain bound 1 %"),
               ("**`fidelity.json` (MESO gain bound 0.5 %, the default)**", "fidelity.json",
                "gain bound 0.5 %, the default")]
    speeds = {c: [k * boundaries[c] for k in FACTORS] for c in CASES}
    configs, refused = [], {}
    for i, (label, source, meso) in enumerate(designs):
        mesos[meso][0].result()
        try:
            configs.append((label, synthesize(cli, design_file(source, mesos[meso][1], work),
                                              work, f"f{i}")))
        except RuntimeError as e:  # synthesize refuses it (its message says why)
            refused[label] = str(e).split("error: ", 1)[-1]
    # fidelity_robustness.run names its files by case, speed and rig: one folder per design.
    def folder(name):
        os.makedirs(f"{work}/{name}", exist_ok=True)
        return f"{work}/{name}"
    ideal = {c: [pool.submit(run, cli, configs[0][1], "ideal", "", c, v, 40, folder("ideal"))
                 for v in speeds[c]] for c in CASES}
    default_rig = os.path.join(ROOT, "data", "rig", "default.json")
    sims = [(label, {c: [pool.submit(run, cli, config, "sim", default_rig, c, v, 40,
                                     folder(f"f{i}")) for v in speeds[c]] for c in CASES})
            for i, (label, config) in enumerate(configs)]
    rows = {label: {"design": label, "refused": why} for label, why in refused.items()}
    for label, per_case in sims:
        row = {"design": label}
        for c in CASES:
            fi = [r.result() for r in ideal[c]]
            fs = [r.result() for r in per_case[c]]
            row[c] = {"onset_ideal_mps": onset(speeds[c], [f["alpha_amplitude_rad"] for f in fi]),
                      "onset_vsds_mps": onset(speeds[c], [f["alpha_amplitude_rad"] for f in fs]),
                      "lco": [f["lco"] for f in fs],
                      "frequency_hz": [f["frequency_hz"] for f in fs],
                      "alpha_ratio": [s["alpha_amplitude_rad"] / i["alpha_amplitude_rad"]
                                      for s, i in zip(fs, fi)]}
        rows[label] = row
    return {"factors": FACTORS, "rows": [rows[label] for label, _, _ in designs]}


def pct(x):
    return f"{100 * x:.0f} %"


STAMP = "<!-- generated by tests/bench/design_studies.py -->"


def render_weights(weights):
    lines = [STAMP, "",
             "Weight study: the demo's identified models and MESO, 60 s runs, seed 1; UIE-LQG "
             "amplitudes relative to the ideal springs, lag plunge / pitch (negative: lead).", "",
             "| weights (others as `tuned.json`) | case 1 UIE-LQG: α, h, f | pitch NRMSE, lag "
             "plunge / pitch | case 2 UIE-LQG: α, h, f | pitch NRMSE, lag plunge / pitch | LQG: "
             "LCO, largest α / ideal |", "|---|---|---|---|---|---|"]
    for r in weights["rows"]:
        cells = [r["design"]]
        for c in CASES:
            x = r[c]
            cells.append(f"{pct(x['alpha_ratio'])}, {pct(x['h_ratio'])}, "
                         f"{x['frequency_hz']:.2f} Hz (ideal {x['ideal_frequency_hz']:.2f})")
            cells.append(f"{x['pitch_nrmse_percent']:.1f} %, {x['lag_deg'][0]:.1f}° / "
                         f"{x['lag_deg'][1]:.1f}°")
        lqg = [r[c] for c in CASES]
        cells.append(("LCO" if any(x["lqg_lco"] for x in lqg) else "no LCO") +
                     f", {pct(max(x['lqg_alpha_ratio'] for x in lqg))}")
        lines.append("| " + " | ".join(cells) + " |")
    d = weights["default_json_case1_30s"]
    lines += ["", f"`default.json` as it is (the printed drive models, the hand-tuned MESO), case 1 "
              f"under UIE-LQG, 30 s: {'an LCO' if d['lco'] else 'no LCO'}, α "
              f"{d['alpha_amplitude_rad']:.4f} rad, NRMSE plunge / pitch "
              f"{d['nrmse_percent'][0]:.0f} % / {d['nrmse_percent'][1]:.0f} %."]
    return "\n".join(lines) + "\n"


def render_fidelity(fidelity):
    lines = [STAMP, "",
             "Fidelity study: 40 s runs at "
             f"{' / '.join(f'{k:g}' for k in fidelity['factors'])} × the linear boundary, α "
             "relative to the ideal springs, the onset extrapolated from α² at the first two "
             "factors on both rigs.", "",
             "| design (MESO) | case 1 onset [m/s] (ideal) | case 1 α / ideal | case 2 onset "
             "[m/s] (ideal) | case 2 α / ideal |", "|---|---|---|---|---|"]
    for r in fidelity["rows"]:
        cells = [r["design"]]
        if "refused" in r:
            lines.append(f"| {r['design']} | refused by `vsds synthesize`: {r['refused']} | - | - "
                         "| - |")
            continue
        for c in CASES:
            x = r[c]
            err = 100 * (x["onset_vsds_mps"] / x["onset_ideal_mps"] - 1)
            cells.append(f"{x['onset_vsds_mps']:.3f} ({err:+.2f} %; ideal "
                         f"{x['onset_ideal_mps']:.3f})")
            cells.append(" / ".join(f"{a:.3f}" for a in x["alpha_ratio"]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(weights, fidelity, out):
    folder = os.path.dirname(out)
    for name, text in (("design_weights.md", render_weights(weights)),
                       ("design_fidelity.md", render_fidelity(fidelity))):
        open(os.path.join(folder, name), "w").write(text)
        print(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "bench", "design_studies"))
    ap.add_argument("--render", action="store_true",
                    help="only write the .md again from the .json (no runs)")
    a = ap.parse_args()
    if a.render:
        data = json.load(open(a.out + ".json"))
        write_tables(data["weights"], data["fidelity"], a.out)
        return
    cli = Cli(a.build_dir)
    boundaries = {c: json.loads(cli("flutter", "--scenario",
                                    os.path.join(ROOT, "data", "scenarios", f"{c}.json"),
                                    "--json"))["flutter_speed_mps"] for c in CASES}
    with tempfile.TemporaryDirectory(prefix="vsds_designs_") as work, \
            cf.ThreadPoolExecutor(a.jobs) as pool:
        weights = weight_study(cli, pool, work)
        print("weight study done", file=sys.stderr)
        fidelity = fidelity_study(cli, pool, work, boundaries)
    json.dump({"boundaries_mps": boundaries, "weights": weights, "fidelity": fidelity},
              open(a.out + ".json", "w"), indent=1)
    write_tables(weights, fidelity, a.out)


if __name__ == "__main__":
    main()
