#!/usr/bin/python3
"""Independent check of the default rig's calibration (not run by CTest; needs SciPy).

Fits an order-2 continuous-time output-error model y = (b1 s + b0)/(s^2 + a1 s + a0) u (ZOH at the
log's rate, zero initial state, no delay, no offset: what a plain order-2 identification does) to a
`vsds chirp` log by nonlinear least squares, and compares poles and DC gain with the rig's true
drive model from data/rig/default.json.

usage: check_chirp_fit.py LOG.csv plunge|pitch [RIG.json]
"""
import json, os, sys
import numpy as np
from scipy import optimize, signal

log, dof = sys.argv[1], sys.argv[2]
rig_path = sys.argv[3] if len(sys.argv) > 3 else os.path.join(
    os.path.dirname(__file__), "..", "..", "data", "rig", "default.json")
meta = {}
with open(log) as f:
    for line in f:
        if line.startswith("#") and ":" in line:
            k, v = line[1:].split(":", 1)
            meta[k.strip()] = v.strip()
with open(log) as f:
    lines = [l for l in f if not l.startswith("#")]
header = lines[0].strip().split(",")
data = np.loadtxt(lines[1:], delimiter=",")
t, u, y = (data[:, header.index(k)] for k in ("t", "u", "y"))
ts = t[1] - t[0]
drive = json.load(open(rig_path))[dof]["drive_model"]
A, B, C = (np.array(drive[k], float) for k in ("A", "B", "C"))
num_true, den_true = signal.ss2tf(A, B, C, np.zeros((1, 1)))

def simulate(p):
    b1, b0, a1, a0 = p
    bd, ad, _ = signal.cont2discrete(([b1, b0], [1.0, a1, a0]), ts, method="zoh")
    return signal.lfilter(np.ravel(bd), ad, u)

def fit(yh):
    return 100 * (1 - np.linalg.norm(y - yh) / np.linalg.norm(y - y.mean()))

p_true = np.array([num_true[0][1], num_true[0][2], den_true[1], den_true[2]])
# Start 30 % away from the truth so the check shows convergence, not a copy.
p0 = p_true * np.array([1.3, 0.7, 1.3, 0.7])
res = optimize.least_squares(lambda p: simulate(p) - y, p0, x_scale=np.abs(p0), method="lm")
p = res.x
poles_id = np.roots([1.0, p[2], p[3]])
poles_true = np.roots(den_true)
dc_id, dc_true = p[1] / p[3], num_true[0][2] / den_true[2]
print(f"log {log} ({meta.get('dof')}, {meta.get('f0_hz')}-{meta.get('f1_hz')} Hz, "
      f"{len(y)} samples)")
print(f"order-2 OE fit {fit(simulate(p)):.2f} %   true-model fit {fit(simulate(p_true)):.2f} %")
print(f"poles identified {np.sort_complex(poles_id)}  true {np.sort_complex(poles_true)}")
print(f"|pole| error {abs(abs(poles_id[0]) / abs(poles_true[0]) - 1) * 100:.2f} %, "
      f"damping ratio id {-poles_id[0].real / abs(poles_id[0]):.4f} "
      f"true {-poles_true[0].real / abs(poles_true[0]):.4f}")
print(f"DC gain identified {dc_id:.5g}  true {dc_true:.5g}  error {(dc_id / dc_true - 1) * 100:.2f} %")
