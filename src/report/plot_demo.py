#!/usr/bin/python3
"""Figures of the vsds demo report.

Reads the plot-data CSV files that `vsds demo` writes into its output folder (all columns named, SI units)
and writes one PNG per figure next to them. Run by `vsds demo`; can be re-run by hand:
    /usr/bin/python3 src/report/plot_demo.py reports/demo
Needs python3-matplotlib (Debian). Never used by the library itself.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

WIDTH_IN = 7.5  # readable at page width
DPI = 130


def read_csv(path):
    """Returns {column: [floats]} of a CSV with '#' comment lines and a header row."""
    cols = {}
    with open(path, newline="") as f:
        rows = (line for line in f if not line.startswith("#"))
        reader = csv.reader(rows)
        header = next(reader)
        for name in header:
            cols[name] = []
        for row in reader:
            for name, cell in zip(header, row):
                try:
                    cols[name].append(float(cell))
                except ValueError:
                    cols[name].append(math.nan)
    return cols


def save(fig, out_dir, name):
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, name), dpi=DPI)
    plt.close(fig)


def fig_identification(out_dir, dof, unit):
    ts = os.path.join(out_dir, f"plot_ident_{dof}_time.csv")
    bode = os.path.join(out_dir, f"plot_ident_{dof}_bode.csv")
    res = os.path.join(out_dir, f"plot_ident_{dof}_residuals.csv")
    if not (os.path.exists(ts) and os.path.exists(bode) and os.path.exists(res)):
        return
    d = read_csv(ts)
    fig, ax = plt.subplots(1, 1, figsize=(WIDTH_IN, 3.0))
    ax.plot(d["t_s"], d["y_measured"], lw=0.6, label="measured (validation chirp)")
    ax.plot(d["t_s"], d["y_simulated"], lw=0.6, label="model, simulated")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{'force' if dof == 'plunge' else 'torque'} [{unit}]")
    ax.set_title(f"{dof}: measured vs simulated output (validation data)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, out_dir, f"ident_{dof}_time.png")

    b = read_csv(bode)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH_IN, 4.6), sharex=True)
    a1.semilogx(b["f_hz"], b["empirical_mag_db"], ".", ms=2, label="empirical (Welch)")
    a1.semilogx(b["f_hz"], b["model_mag_db"], lw=1.2, label="identified model")
    a1.semilogx(b["f_hz"], b["true_mag_db"], "--", lw=1.0, label="drive model of the simulated rig")
    a1.set_ylabel(f"|G| [dB {unit}/V]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3, which="both")
    a2.semilogx(b["f_hz"], b["empirical_phase_deg"], ".", ms=2)
    a2.semilogx(b["f_hz"], b["model_phase_deg"], lw=1.2)
    a2.semilogx(b["f_hz"], b["true_phase_deg"], "--", lw=1.0)
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    a2.grid(alpha=0.3, which="both")
    a1.set_title(f"{dof}: frequency response, model vs empirical estimate")
    save(fig, out_dir, f"ident_{dof}_bode.png")

    r = read_csv(res)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(WIDTH_IN, 2.8))
    for ax, key, title in ((a1, "autocorrelation", "residual autocorrelation"),
                           (a2, "cross_correlation", "input-residual cross-correlation")):
        ax.vlines(r["lag"], 0, r[key], lw=0.8)
        ax.plot(r["lag"], r["band"], "r--", lw=0.8, label="99 % band")
        ax.plot(r["lag"], [-v for v in r["band"]], "r--", lw=0.8)
        ax.set_xlabel("lag [samples]")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    save(fig, out_dir, f"ident_{dof}_residuals.png")


def fig_meso(out_dir):
    path = os.path.join(out_dir, "plot_meso_closeup.csv")
    if not os.path.exists(path):
        return
    d = read_csv(path)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH_IN, 4.8), sharex=True)
    a1.plot(d["t_s"], [1e3 * v for v in d["h_true_m"]], lw=1.0, label="true")
    a1.step(d["t_s"], [1e3 * v for v in d["h_encoder_m"]], where="post", lw=0.8, label="encoder")
    a1.plot(d["t_s"], [1e3 * v for v in d["h_meso_m"]], lw=0.8, label="MESO")
    a1.set_ylabel("plunge h [mm]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(d["t_s"], d["v_true_m_s"], lw=1.2, label="true")
    a2.plot(d["t_s"], d["v_difference_m_s"], lw=0.5, alpha=0.6, label="encoder difference")
    a2.plot(d["t_s"], d["v_filtered_derivative_m_s"], lw=0.9, label="filtered derivative")
    a2.plot(d["t_s"], d["v_meso_m_s"], lw=0.9, label="MESO (tuned)")
    a2.set_ylabel("plunge velocity [m/s]")
    a2.set_xlabel("time [s]")
    a2.legend(fontsize=8, ncol=2)
    a2.grid(alpha=0.3)
    a1.set_title("velocity from the coarse plunge encoder: MESO vs filtered derivative")
    save(fig, out_dir, "meso_closeup.png")


def fig_tracking(out_dir, case):
    fig, axes = plt.subplots(2, 2, figsize=(WIDTH_IN, 5.0))
    found = False
    for col, ctrl in enumerate(("lqg", "uie-lqg")):
        path = os.path.join(out_dir, f"plot_run_{case}_{ctrl}.csv")
        if not os.path.exists(path):
            continue
        found = True
        d = read_csv(path)
        # A 1 s close-up inside the measured window (the last quarter of the run), where the LCO
        # has settled: the whole run at this scale would be a solid band.
        t_end = max(d["t_s"])
        t0 = 0.75 * t_end
        idx = [i for i, t in enumerate(d["t_s"]) if t0 <= t <= t0 + 1.0]
        d = {k: [v[i] for i in idx] for k, v in d.items()}
        for row, (ref, meas, label, unit) in enumerate(
                (("force_ref_n", "force_n", "plunge force", "N"),
                 ("torque_ref_nm", "torque_nm", "pitch torque", "N·m"))):
            ax = axes[row][col]
            ax.plot(d["t_s"], d[ref], lw=1.0, label="reference F_s(true state)")
            ax.plot(d["t_s"], d[meas], lw=0.6, label="measured")
            ax.set_title(f"{ctrl.upper()}: {label} (1 s close-up)", fontsize=9)
            ax.set_ylabel(f"[{unit}]")
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("time [s]")
            if row == 0 and col == 0:
                ax.legend(fontsize=7)
    if found:
        save(fig, out_dir, f"tracking_{case}.png")
    else:
        plt.close(fig)


def fig_response(out_dir, case):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH_IN, 4.8), sharex=True)
    found = False
    for name, label, style in (("ideal", "ideal springs", "-"), ("uie-lqg", "VSDS, UIE-LQG", "-"),
                               ("lqg", "VSDS, standard LQG", "-")):
        path = os.path.join(out_dir, f"plot_run_{case}_{name}.csv")
        if not os.path.exists(path):
            continue
        found = True
        d = read_csv(path)
        a1.plot(d["t_s"], [1e3 * v for v in d["h_m"]], style, lw=0.8, label=label)
        a2.plot(d["t_s"], [math.degrees(v) for v in d["alpha_rad"]], style, lw=0.8, label=label)
    if not found:
        plt.close(fig)
        return
    a1.set_ylabel("plunge h [mm]")
    a2.set_ylabel("pitch α [deg]")
    a2.set_xlabel("time [s]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    a1.set_title(f"{case}: aeroelastic response")
    save(fig, out_dir, f"response_{case}.png")


def fig_flutter(out_dir, cases):
    """V-g / V-f from `vsds flutter --vg` data: one line per aeroelastic mode (the upper member of
    each complex-conjugate eigenvalue pair), the scenario airspeeds marked."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH_IN, 5.2), sharex=True)
    found = False
    styles = {0: "-", 1: "--"}
    for ci, (case, speed) in enumerate(cases):
        path = os.path.join(out_dir, f"flutter_{case}_vg.csv")
        if not os.path.exists(path):
            continue
        found = True
        d = read_csv(path)
        u = d["speed_mps"]
        for m in range(1, 5):
            imag = d[f"mode{m}_imag"]
            if not any(v > 0 for v in imag):
                continue  # the lower member of a conjugate pair throughout
            zeta = [z if im > 0 else math.nan for z, im in zip(d[f"mode{m}_damping_ratio"], imag)]
            freq = [f if im > 0 else math.nan for f, im in zip(d[f"mode{m}_frequency_hz"], imag)]
            a1.plot(u, zeta, styles.get(ci, ":"), lw=1.0, label=f"{case}, mode {m}")
            a2.plot(u, freq, styles.get(ci, ":"), lw=1.0, label=f"{case}, mode {m}")
        for ax in (a1, a2):
            ax.axvline(speed, ls=":", lw=1.0, color="k")
        a1.annotate(f"{case}: {speed} m/s", (speed, 0.0), xytext=(3, 6), textcoords="offset points",
                    fontsize=7, rotation=90)
    if not found:
        plt.close(fig)
        return
    a1.axhline(0.0, color="k", lw=0.6)
    a1.set_ylabel("damping ratio ζ [-]")
    a1.set_ylim(-0.1, 0.5)
    a2.set_ylabel("frequency [Hz]")
    a2.set_xlabel("airspeed U [m/s]")
    a2.set_xlim(0, 30)
    a1.legend(fontsize=7, ncol=2)
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    a1.set_title("V-g / V-f diagram (linearized airfoil on the virtual springs' linear parts)")
    save(fig, out_dir, "flutter_vg.png")


def read_sweep(path):
    """The vsds.sweep/1 CSV as a list of row dicts (numbers as floats, empty cells as NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d = {}
        for k, v in r.items():
            try:
                d[k] = float(v) if v != "" else math.nan
            except ValueError:
                d[k] = v
        out.append(d)
    return out


RIG_STYLE = {"ideal": ("ideal springs", "C0", "o"), "sim": ("UIE-LQG", "C3", "s"),
             "lqg": ("standard LQG", "C2", "^")}


def fig_campaign_vg(out_dir, case):
    """V-g / V-f of the flutter mode: the free-decay fits of the campaign (ideal springs, UIE-LQG)
    beside the linearized airfoil (`vsds flutter --vg`)."""
    path = os.path.join(out_dir, case["sweep_file"])
    vg_path = os.path.join(out_dir, f"flutter_{case['name']}_vg.csv")
    if not os.path.exists(path) or not os.path.exists(vg_path):
        return
    rows = read_sweep(path)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH_IN, 6.0), sharex=True)
    speeds = [r["airspeed_mps"] for r in rows]
    lo, hi = min(speeds) * 0.95, max(speeds) * 1.02
    vg = read_csv(vg_path)
    for m in range(1, 5):
        imag = vg[f"mode{m}_imag"]
        if not any(v > 0 for v in imag):
            continue
        pts = [(u, z, f) for u, z, f, im in zip(vg["speed_mps"], vg[f"mode{m}_damping_ratio"],
                                                 vg[f"mode{m}_frequency_hz"], imag)
               if im > 0 and lo <= u <= hi]
        if pts:
            a1.plot([p[0] for p in pts], [p[1] for p in pts], "k-", lw=1.0,
                    label="linear (vsds flutter)")
            a2.plot([p[0] for p in pts], [p[2] for p in pts], "k-", lw=1.0)
    for rig in ("ideal", "sim"):
        pts = [r for r in rows if r["rig"] == rig and r["fit_ok"] == 1 and
               not math.isnan(r["flutter_damping_ratio"])]
        if not pts:
            continue
        label, color, marker = RIG_STYLE[rig]
        u = [r["airspeed_mps"] for r in pts]
        a1.errorbar(u, [r["flutter_damping_ratio"] for r in pts],
                    yerr=[r["flutter_damping_std"] for r in pts], fmt=marker, color=color, ms=4,
                    capsize=2, label=f"{label}, free-decay fit")
        a2.errorbar(u, [r["flutter_frequency_hz"] for r in pts],
                    yerr=[r["flutter_frequency_std_hz"] for r in pts], fmt=marker, color=color,
                    ms=4, capsize=2)
    onset = case["linear_onset_mps"]
    for ax in (a1, a2):
        ax.axvline(onset, ls=":", lw=1.0, color="k")
        ax.grid(alpha=0.3)
    a1.axhline(0.0, color="k", lw=0.6)
    a1.set_ylabel("flutter-mode damping ratio ζ [-]")
    a2.set_ylabel("flutter-mode frequency [Hz]")
    a2.set_xlabel("airspeed U [m/s]")
    a2.set_xlim(lo, hi)
    a1.legend(fontsize=7)
    a1.set_title(f"{case['name']}: V-g / V-f, experiment (free decay) vs linear prediction")
    save(fig, out_dir, f"campaign_vg_{case['name']}.png")


def fig_campaign_lco(out_dir, campaign):
    """LCO bifurcation diagram: α amplitude against airspeed / linear onset, every rig."""
    if not campaign:
        return
    fig, axes = plt.subplots(1, len(campaign), figsize=(WIDTH_IN, 3.6), squeeze=False)
    for ax, case in zip(axes[0], campaign):
        onset = case["linear_onset_mps"]
        for key, file in (("sim", case["sweep_file"]), ("lqg", case["lqg_sweep_file"])):
            path = os.path.join(out_dir, file)
            if not os.path.exists(path):
                continue
            rows = read_sweep(path)
            rigs = ("ideal", "sim") if key == "sim" else ("sim",)
            for rig in rigs:
                style = RIG_STYLE["lqg" if key == "lqg" else rig]
                pts = sorted((r["airspeed_mps"] / onset, r["alpha_amplitude_rad"] * 180 / math.pi)
                             for r in rows if r["rig"] == rig)
                ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=style[2], color=style[1],
                        ms=3, lw=1.0, label=style[0])
        ax.axvline(1.0, ls=":", lw=1.0, color="k")
        ax.set_xlabel("U / linear onset [-]")
        ax.set_title(case["name"], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("α amplitude, last quarter [deg]")
    axes[0][0].legend(fontsize=7)
    save(fig, out_dir, "campaign_lco.png")


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else "reports/demo"
    results_path = os.path.join(out_dir, "results.json")
    results = {}
    if os.path.exists(results_path):
        with open(results_path) as f:
            results = json.load(f)
    fig_identification(out_dir, "plunge", "N")
    fig_identification(out_dir, "pitch", "N·m")
    fig_meso(out_dir)
    cases = [(c["name"], c["airspeed_mps"]) for c in results.get("scenarios", [])]
    for case, _ in cases:
        fig_tracking(out_dir, case)
        fig_response(out_dir, case)
    fig_flutter(out_dir, cases)
    for case in results.get("campaign", []):
        fig_campaign_vg(out_dir, case)
    fig_campaign_lco(out_dir, results.get("campaign", []))


if __name__ == "__main__":
    main()
