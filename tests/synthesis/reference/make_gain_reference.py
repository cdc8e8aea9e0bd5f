#!/usr/bin/python3
"""Independent reference gains for tests/synthesis/uie_lqg_test.cc, computed with SciPy
(scipy.linalg.solve_continuous_are / solve_discrete_are / expm / pinv), following the weight
semantics of ../shared/spec/interfaces.md and the discrete conventions of
src/config/controller_config.h (ZOH plant augmented with the one-sample computation delay,
continuous weights times Ts, measurement noise / Ts). Output: gains_reference.json beside this
script (committed; the C++ tests never need SciPy).

Run: /usr/bin/python3 tests/synthesis/reference/make_gain_reference.py
"""
import json
import os

import numpy as np
import scipy
from scipy.linalg import expm, pinv, solve_continuous_are, solve_discrete_are

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..", "..")


def zoh(A, B, Ts):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * Ts
    M[:n, n:] = B * Ts
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def continuous(A, B, C, w):
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    Aa = np.block([[A, np.zeros((n, p))], [-C, np.zeros((p, p))]])
    Ba = np.vstack([B, np.zeros((p, m))])
    Qa = np.block([[C.T @ w["Wy"] @ C, np.zeros((n, p))], [np.zeros((p, n)), w["Wi"]]])
    X = solve_continuous_are(Aa, Ba, Qa, w["Wu"])
    K = np.linalg.solve(w["Wu"], Ba.T @ X)
    Kx, Kw = K[:, :n], K[:, n:]
    P = solve_continuous_are(A.T, C.T, w["Wp"], w["Vm"])
    L = P @ C.T @ np.linalg.inv(w["Vm"])
    Ae = A - L @ C
    Pv = solve_continuous_are(Ae.T, C.T, w["Ws"], w["Vs"])
    Lv = Pv @ C.T @ np.linalg.inv(w["Vs"])
    Kd = pinv(B) @ Lv
    Kr = np.linalg.inv(C @ np.linalg.solve(B @ Kx - A, B))
    return {"Kx": Kx, "Kw": Kw, "L": L, "Kd": Kd, "Kr": Kr}


def discrete_dare(A, B, C, w, Ts):
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    Ad, Bd = zoh(A, B, Ts)
    nz = n + m
    Phi = np.zeros((nz, nz)); Phi[:n, :n] = Ad; Phi[:n, n:] = Bd
    Gam = np.zeros((nz, m)); Gam[n:, :] = np.eye(m)
    H = np.zeros((p, nz)); H[:, :n] = C
    Aa = np.block([[Phi, np.zeros((nz, p))], [-Ts * H, np.eye(p)]])
    Ba = np.vstack([Gam, np.zeros((p, m))])
    Qa = Ts * np.block([[H.T @ w["Wy"] @ H, np.zeros((nz, p))], [np.zeros((p, nz)), w["Wi"]]])
    Ra = Ts * w["Wu"]
    X = solve_discrete_are(Aa, Ba, Qa, Ra)
    K = np.linalg.solve(Ra + Ba.T @ X @ Ba, Ba.T @ X @ Aa)
    Kx, Kw = K[:, :nz], K[:, nz:]

    def predictor(F, Hm, W, V):
        P = solve_discrete_are(F.T, Hm.T, W, V)
        return F @ P @ Hm.T @ np.linalg.inv(V + Hm @ P @ Hm.T)

    Wd = np.zeros((nz, nz)); Wd[:n, :n] = Ts * w["Wp"]
    L = predictor(Phi, H, Wd, w["Vm"] / Ts)
    Wu = np.zeros((nz, nz)); Wu[:n, :n] = Ts * w["Ws"]
    Lv = predictor(Phi - L @ H, H, Wu, w["Vs"] / Ts)
    Kd = pinv(Bd) @ Lv[:n, :]
    Kr = np.linalg.inv(H @ np.linalg.solve(np.eye(nz) - Phi + Gam @ Kx, Gam))
    return {"Kx": Kx, "Kw": Kw, "L": L, "Kd": Kd, "Kr": Kr}


def scalar_weights(n, m, p, ow, iw, uw, pn, mn, sw, vw):
    return {"Wy": ow * np.eye(p), "Wi": iw * np.eye(p), "Wu": uw * np.eye(m), "Wp": pn * np.eye(n),
            "Vm": mn * np.eye(p), "Ws": sw * np.eye(n), "Vs": vw * np.eye(p)}


def load_model(path):
    with open(path) as f:
        j = json.load(f)
    return np.array(j["A"], float), np.array(j["B"], float), np.array(j["C"], float)


def tolist(d):
    return {k: np.atleast_2d(v).tolist() for k, v in d.items()}


def main():
    cases = []
    default_w = dict(ow=0.1, iw=10, uw=1, pn=100, mn=1, sw=1e5, vw=1)
    for name in ["plunge", "pitch"]:
        A, B, C = load_model(os.path.join(ROOT, "data", "models", name + ".json"))
        cases.append((name, A, B, C, default_w, None))
    # One state (first-order drive), four states (drive with a belt resonance), and a MIMO
    # two-input two-output three-state plant with full matrix weights.
    cases.append(("one_state", np.array([[-50.0]]), np.array([[20.0]]), np.array([[2.0]]),
                  dict(ow=1, iw=50, uw=0.5, pn=10, mn=0.1, sw=1e3, vw=1), None))
    A4 = np.array([[-5.0, 300.0, 0, 0], [-300.0, -40.0, 50.0, 0], [0, 0, -2.0, 800.0],
                   [0, -30.0, -800.0, -60.0]])
    B4 = np.array([[10.0], [5.0], [0.0], [20.0]])
    C4 = np.array([[1.0, 0.2, 0.5, 0.0]])
    cases.append(("four_state", A4, B4, C4, dict(ow=0.5, iw=20, uw=1, pn=50, mn=1, sw=1e4, vw=1), None))
    A3 = np.array([[-20.0, 100.0, 0.0], [-100.0, -30.0, 10.0], [0.0, 5.0, -60.0]])
    B3 = np.array([[5.0, 0.0], [1.0, 2.0], [0.0, 8.0]])
    C3 = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 1.0]])
    mw = {"Wy": np.array([[1.0, 0.2], [0.2, 2.0]]), "Wi": np.array([[10.0, 0.0], [0.0, 20.0]]),
          "Wu": np.array([[1.0, 0.1], [0.1, 0.5]]), "Wp": np.diag([10.0, 20.0, 30.0]),
          "Vm": np.array([[1.0, 0.0], [0.0, 2.0]]), "Ws": np.diag([1e3, 2e3, 3e3]),
          "Vs": np.eye(2)}
    cases.append(("mimo_3x2x2", A3, B3, C3, None, mw))
    out = {"generator": "tests/synthesis/reference/make_gain_reference.py",
           "scipy_version": scipy.__version__, "numpy_version": np.__version__,
           "rate_hz": 10000.0, "filter_time_constant_s": 0.01, "cases": []}
    Ts = 1.0 / out["rate_hz"]
    for name, A, B, C, sw, mw_ in cases:
        n, m, p = A.shape[0], B.shape[1], C.shape[0]
        w = mw_ if mw_ is not None else scalar_weights(n, m, p, **sw)
        out["cases"].append({
            "name": name, "A": A.tolist(), "B": B.tolist(), "C": C.tolist(),
            "weights": {k: v.tolist() for k, v in w.items()},
            "continuous": tolist(continuous(A, B, C, w)),
            "discrete_dare": tolist(discrete_dare(A, B, C, w, Ts))})
    with open(os.path.join(HERE, "gains_reference.json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
