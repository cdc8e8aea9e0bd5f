#!/usr/bin/python3
"""SciPy/NumPy side of the vsds peer comparison; same line protocol as peers_octave_server.m.

run_peers.py starts this once, so the interpreter start-up and the imports are paid once and every
timing is in-process (time.perf_counter around the call only). Requests, one JSON object per line:
  {"op":"versions"}
  {"op":"riccati","problem":FILE,"discrete":bool,"budget_s":S,"max_repeats":N}
      scipy.linalg.solve_continuous_are / solve_discrete_are (default balancing)
  {"op":"step","law":FILE,"steps":N,"repeats":R}   the runtime control law in NumPy, one period per iteration
Each answer is one line "@@PEERS <json>".
"""
import json
import platform
import statistics
import sys
import time

import numpy as np
import scipy
import scipy.linalg


def load_problem(path):
  with open(path) as f:
    p = json.load(f)
  A = np.array(p["A"], dtype=float)
  Q = np.array(p["Q"], dtype=float)
  if "G" in p:
    # G = B R^-1 B' given directly: factor G = B B' (symmetric PSD) and use R = I.
    w, V = np.linalg.eigh((np.array(p["G"]) + np.array(p["G"]).T) / 2)
    keep = w > 0
    B = V[:, keep] * np.sqrt(w[keep])
    R = np.eye(B.shape[1])
  else:
    B = np.array(p["B"], dtype=float).reshape(A.shape[0], -1)
    R = np.array(p["R"], dtype=float).reshape(B.shape[1], B.shape[1])
  S = np.array(p["S"], dtype=float).reshape(B.shape) if "S" in p else None
  return A, B, Q, R, S


def time_call(f, budget_s, max_repeats):
  """Median of individual call times; repeats until the time budget is used (at least 5 calls)."""
  times = []
  t0 = time.perf_counter()
  while len(times) < 5 or (time.perf_counter() - t0 < budget_s and len(times) < max_repeats):
    s = time.perf_counter()
    f()
    times.append(time.perf_counter() - s)
  return statistics.median(times), min(times), len(times)


def op_riccati(req):
  A, B, Q, R, S = load_problem(req["problem"])
  solver = scipy.linalg.solve_discrete_are if req["discrete"] else scipy.linalg.solve_continuous_are
  f = lambda: solver(A, B, Q, R, s=S)
  try:
    X = f()
  except Exception as e:  # noqa: BLE001 - the peer's refusal is a result to report, not a crash
    return {"ok": False, "error": "%s: %s" % (type(e).__name__, e)}
  Sm = np.zeros_like(B) if S is None else S
  if req["discrete"]:
    K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A + Sm.T)
  else:
    K = np.linalg.solve(R, B.T @ X + Sm.T)
  t, tmin, n = time_call(f, req.get("budget_s", 0.5), req.get("max_repeats", 2000))
  return {"ok": True, "X": X.tolist(), "K": K.tolist(), "time_s": t, "time_min_s": tmin, "repeats": n}


class DofState:
  __slots__ = ("x", "xw", "xf", "u")


def op_step(req):
  """The runtime's per-period control law (system.md sections 4-5, discrete form), for both DOFs:

    MESO as vsds runs it (observer/meso.h): error coordinates E = Z - [q_prev; 0; 0], slope
        s = (q - q_prev)/T, E <- Phi(n) E + gamma(n) s, Z = E + [q; 0; 0], with n = 1/sqrt(e'e + 1)
        held at its value for the midpoint error (start error + error predicted with the start n)/2,
        Phi/gamma interpolated linearly in n between the 65 tabulated exact nodes, and the exact
        n = 1 node when e'e < 1e-6  (Z is 3x2: rows z1, z2, z3; one column per DOF)
    reference per DOF:  r = sign * (c z2 + k(z1) z1),  k(q) = sum k_i q^i
    UIE-LQG per DOF:    yhat = C x; innov = y - yhat; de = Cf xf + Kd innov
        uc = -Kx x - Kw xw + Kr r;  u = uc - de;  slew limit then voltage limit
        x = Ad x + Bd uc + L innov;  xw += T (r - y);  xf = Afd xf + Bfd de
  Written with NumPy arrays as a NumPy user would (matrix-vector products per step).
  """
  with open(req["law"]) as f:
    law = json.load(f)
  T = 1.0 / law["rate_hz"]
  table = np.array(law["meso_phi"])
  gtab = np.array(law["meso_gamma"])
  nint = table.shape[0] - 1
  lin2 = float(law["meso_linear_region_squared_error"])

  def locate(nv):
    t = nv * nint
    j = min(max(int(t), 0), nint - 1)
    return j, t - j
  dofs = []
  for name in ("plunge", "pitch"):
    d = law["dofs"][name]
    dofs.append({
        "Ad": np.array(d["Ad"]), "Bd": np.array(d["Bd"]).reshape(-1), "C": np.array(d["C"]).reshape(-1),
        "Kx": np.array(d["Kx"]).reshape(-1), "L": np.array(d["L"]).reshape(-1),
        "Kw": float(d["Kw"]), "Kr": float(d["Kr"]), "Kd": float(d["Kd"]), "Cf": float(d["Cf"]),
        "Afd": float(d["Afd"]), "Bfd": float(d["Bfd"]), "kpoly": np.array(d["stiffness_poly"])[::-1],
        "damping": float(d["damping"]), "sign": float(d["sign"]), "vmax": float(d["voltage_max_v"]),
        "slew": float(d["slew_v_per_s"]) * T})
  n = int(req["steps"])
  tt = np.arange(n) * T
  q_meas = np.stack([0.01 * np.sin(2 * np.pi * 2.5 * tt), 0.05 * np.sin(2 * np.pi * 2.5 * tt + 0.3)], axis=1)
  f_meas = np.stack([2 * np.sin(2 * np.pi * 2.5 * tt + 0.1), 0.02 * np.sin(2 * np.pi * 2.5 * tt + 0.4)], axis=1)
  times = []
  checksum = 0.0
  for _ in range(int(req["repeats"])):
    Z = np.zeros((3, 2))
    Z[0] = q_meas[0]
    y_prev = q_meas[0].copy()
    states = []
    for d in dofs:
      s = DofState()
      s.x = np.zeros(d["Ad"].shape[0])
      s.xw = s.xf = s.u = 0.0
      states.append(s)
    u_out = np.zeros(2)
    t0 = time.perf_counter()
    for i in range(n):
      y2 = q_meas[i]
      E = Z.copy()
      E[0] -= y_prev
      slope = (y2 - y_prev) / T
      e0 = E[0]
      j, w = (nint - 1, 1.0) if e0 @ e0 < lin2 else locate(1.0 / np.sqrt(e0 @ e0 + 1.0))
      r0 = (1.0 - w) * table[j][0] + w * table[j + 1][0]
      g0 = (1.0 - w) * gtab[j][0] + w * gtab[j + 1][0]
      em = 0.5 * (e0 + (r0 @ E + g0 * slope))
      if em @ em < lin2:
        P, G = table[nint], gtab[nint]
      else:
        j, w = locate(1.0 / np.sqrt(em @ em + 1.0))
        P = (1.0 - w) * table[j] + w * table[j + 1]
        G = (1.0 - w) * gtab[j] + w * gtab[j + 1]
      Z = P @ E + np.outer(G, slope)
      Z[0] += y2
      y_prev = y2
      z1, z2 = Z[0], Z[1]
      for k in range(2):
        d = dofs[k]
        c = states[k]
        r = d["sign"] * (d["damping"] * z2[k] + np.polyval(d["kpoly"], z1[k]) * z1[k])
        y = f_meas[i, k]
        innov = y - d["C"] @ c.x
        de = d["Cf"] * c.xf + d["Kd"] * innov
        uc = -(d["Kx"] @ c.x) - d["Kw"] * c.xw + d["Kr"] * r
        u = uc - de
        u = min(max(min(max(u - c.u, -d["slew"]), d["slew"]) + c.u, -d["vmax"]), d["vmax"])
        c.x = d["Ad"] @ c.x + d["Bd"] * uc + d["L"] * innov
        c.xw += T * (r - y)
        c.xf = d["Afd"] * c.xf + d["Bfd"] * de
        c.u = u
        u_out[k] = u
    times.append(time.perf_counter() - t0)
    checksum = float(u_out[0] + u_out[1])
  return {"ok": True, "time_per_step_s": statistics.median(times) / n, "time_per_step_min_s": min(times) / n,
          "steps": n, "repeats": len(times), "checksum": checksum}


def op_versions(_):
  cfg = {}
  try:
    info = np.show_config(mode="dicts")  # NumPy >= 1.25
    cfg = info.get("Build Dependencies", {}).get("blas", {})
  except TypeError:
    pass
  return {"ok": True, "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
          "blas": cfg.get("name", "")}


OPS = {"versions": op_versions, "riccati": op_riccati, "step": op_step}


def main():
  for line in sys.stdin:
    line = line.strip()
    if not line:
      continue
    try:
      req = json.loads(line)
      if req["op"] == "quit":
        break
      out = OPS[req["op"]](req)
    except Exception as e:  # noqa: BLE001 - answer every request; the driver reports the failure
      out = {"ok": False, "error": "%s: %s" % (type(e).__name__, e)}
    sys.stdout.write("@@PEERS " + json.dumps(out) + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
  main()
