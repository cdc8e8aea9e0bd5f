#!/usr/bin/python3
"""Writes data/logs/pitch_chirp_{est,val}.csv: sample chirp logs of the pitch drive model of
system.md section 3 (1-150 Hz log chirp, 0.5 V, 2 kHz, 2 s, exact ZOH with scipy, 30 dB white sensor
noise, seeds 1 and 2). Independent of the C++ code (scipy's cont2discrete). Run from the checkout:
  /usr/bin/python3 tests/identify/make_sample_logs.py
"""
import numpy as np
from scipy.signal import cont2discrete, dlsim

A = np.array([[18.67, -464.0], [429.1, -716.3]])
B = np.array([[5823.0], [7501.0]])
C = np.array([[0.4412, -0.0669]])
D = np.array([[0.0]])
rate, duration = 2000.0, 2.0
t = np.arange(int(rate * duration)) / rate
k = np.log(150.0 / 1.0) / duration
u = 0.5 * np.sin(2 * np.pi * (np.exp(k * t) - 1.0) / k)
Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), 1.0 / rate, method="zoh")
_, y, _ = dlsim((Ad, Bd, Cd, Dd, 1.0 / rate), u)
y = y[:, 0]
for name, seed in (("est", 1), ("val", 2)):
    rng = np.random.default_rng(seed)
    sigma = np.sqrt(np.mean(y ** 2)) / 10 ** (30 / 20)
    yn = y + sigma * rng.standard_normal(y.size)
    with open(f"data/logs/pitch_chirp_{name}.csv", "w") as f:
        f.write("# source: tests/identify/make_sample_logs.py (pitch drive of system.md, ZOH, 30 dB noise)\n")
        f.write(f"# rate_hz: {rate:g}\n# dof: pitch\n# seed: {seed}\nt,u,y\n")
        for ti, ui, yi in zip(t, u, yn):
            f.write(f"{ti:.4f},{ui:.6f},{yi:.6f}\n")
