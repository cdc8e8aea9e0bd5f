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


if __name__ == "__main__":
    main()
