#!/usr/bin/python3
"""CAREX / DAREX benchmark problems with closed-form stabilizing solutions, as vsds riccati problem files.

Definitions follow the SLICOT benchmark generators BB01AD (CAREX 2.0, continuous) and BB02AD (DAREX 2.0,
discrete) with their default parameters; numbering is theirs (section.example). Only the examples for
which the collection gives the exact solution X are generated. The closed forms are evaluated in 50-digit
arithmetic (mpmath) from the *exact* data and then rounded to double, and each one is checked against its
own Riccati equation at that precision before anything is written, so a transcription error here fails
loudly instead of silently scoring every solver as wrong.

Note: the solvers see the data rounded to double; for the ill-conditioned examples (CAREX 2.3/2.6,
DAREX 2.3/2.4/2.5) that rounding alone moves the true solution by roughly cond * 1e-16, the same for every
tool, so the relative errors reported there have a floor set by the problem, not by the solver.
"""
import json
import os
import sys

import mpmath as mp

mp.mp.dps = 50
# The closed forms must satisfy their equation to far below double precision; 1e-35 relative leaves
# 15 digits of margin at 50-digit working precision for the worst-scaled example (entries up to 1e14).
CLOSED_FORM_SELF_CHECK_TOLERANCE = mp.mpf("1e-35")


def M(rows):
  return mp.matrix([[mp.mpf(v) if not isinstance(v, mp.mpf) else v for v in r] for r in rows])


def eye(n):
  return mp.eye(n)


def zeros(r, c):
  return mp.zeros(r, c)


def ones(r, c):
  m = mp.zeros(r, c)
  for i in range(r):
    for j in range(c):
      m[i, j] = 1
  return m


def diag(v):
  n = len(v)
  m = mp.zeros(n, n)
  for i in range(n):
    m[i, i] = v[i]
  return m


def fro(m):
  return mp.sqrt(sum(m[i, j] ** 2 for i in range(m.rows) for j in range(m.cols)))


def care_residual(A, B, Q, R, X):
  XB = X * B
  return Q + A.T * X + X * A - XB * mp.inverse(R) * XB.T


def dare_residual(A, B, Q, R, X):
  AXB = A.T * X * B
  return A.T * X * A - X - AXB * mp.inverse(R + B.T * X * B) * AXB.T + Q


def carex():
  """Yields (id, title, A, B, Q, R, X) in exact arithmetic."""
  yield ("CAREX 1.1", "Laub 1979, Ex.1", M([[0, 1], [0, 0]]), M([[0], [1]]), M([[1, 0], [0, 2]]), M([[1]]),
         M([[2, 1], [1, 2]]))
  q = M([[9, 6], [6, 4]])
  yield ("CAREX 1.2", "Laub 1979, Ex.2: uncontrollable-unobservable data", M([[4, 3], [-4.5, -3.5]]),
         M([[1], [-1]]), q, M([[1]]), (1 + mp.sqrt(2)) * q)
  eps = mp.mpf("1e-5")
  t = mp.sqrt(1 + eps ** 2)
  x12 = 1 / (2 + t)
  yield ("CAREX 2.1", "Arnold/Laub 1984, Ex.1: (A,B) unstabilizable as eps -> 0 (eps = 1e-5)",
         M([[1, 0], [0, -2]]), M([[eps], [0]]), ones(2, 2), M([[1]]),
         M([[(1 + t) / eps ** 2, x12], [x12, (1 - eps * x12) * (1 + eps * x12) / 4]]))
  eps = mp.mpf("1e7")
  s = mp.sqrt(1 + 2 * eps)
  yield ("CAREX 2.3", "Kenney/Laub/Wette 1989, Ex.2: ill conditioned for eps -> oo (eps = 1e7)",
         M([[0, eps], [0, 0]]), M([[0], [1]]), eye(2), M([[1]]), M([[s / eps, 1], [1, s]]))
  eps = mp.mpf("1e-6")
  d1 = eps + 1
  x1 = (2 * d1 + mp.sqrt(2) * (mp.sqrt(d1 ** 2 + 1) + eps)) / 2
  x2 = x1 / (x1 - d1)
  yield ("CAREX 2.4", "Bai/Qian 1994: ill-conditioned Hamiltonian for eps -> 0 (eps = 1e-6)",
         M([[d1, 1], [1, d1]]), eye(2), eps ** 2 * eye(2), eye(2), M([[x1, x2], [x2, x1]]))
  eps = mp.mpf(0)
  yield ("CAREX 2.5", "Laub 1992: H-infinity problem, eigenvalues +/- eps +/- i (eps = 0)",
         M([[3 - eps, 1], [4, 2 - eps]]), ones(2, 1), M([[4 * eps - 11, 2 * eps - 5], [2 * eps - 5, 2 * eps - 2]]),
         M([[1]]), M([[2, 1], [1, 1]]))
  eps = mp.mpf("1e7")
  C = eye(3) - mp.mpf(2) / 3 * ones(3, 3)
  e2 = eps ** 2
  X = C * diag([e2 + mp.sqrt(e2 ** 2 + 1), 2 * e2 + mp.sqrt(4 * e2 ** 2 + eps),
                3 * e2 + eps * mp.sqrt(9 * e2 + 1)]) * C
  yield ("CAREX 2.6", "Petkov et al. 1987: increasingly badly scaled Hamiltonian as eps -> oo (eps = 1e7)",
         eps * (C * diag([1, 2, 3]) * C), eye(3), C * diag([1 / eps, 1, eps]) * C, eps * eye(3), X)
  for n in (8, 64):
    A = zeros(n, n)
    for i in range(n):
      A[i, i] = -2
      A[i, (i + 1) % n] = 1
      A[(i + 1) % n, i] = 1
    theta = 2 * mp.pi / n
    su = [-2 + 2 * mp.cos(theta * i) + mp.sqrt(5 + 4 * mp.cos(theta * i) * (mp.cos(theta * i) - 2))
          for i in range(n)]
    first = [sum(su[i] * mp.cos(theta * i * j) for i in range(n)) / n for j in range(n)]
    X = zeros(n, n)
    for i in range(n):
      for j in range(n):
        X[i, j] = first[(j - i) % n]
    yield ("CAREX 3.2 (n=%d)" % n, "Laub 1979, Ex.5: circulant matrices", A, eye(n), eye(n), eye(n), X)


def darex():
  yield ("DAREX 1.1", "Van Dooren 1981, Ex.II: singular R matrix", M([[2, -1], [1, 0]]), M([[1], [0]]),
         M([[0, 0], [0, 1]]), M([[0]]), eye(2))
  yield ("DAREX 1.3", "Jonckheere 1981: (A,B) controllable, no solution X <= 0", M([[0, 1], [0, 0]]),
         M([[0], [1]]), M([[1, 2], [2, 4]]), M([[1]]), M([[1, 2], [2, 2 + mp.sqrt(5)]]))
  # DAREX 1.4 (Sun 1998) is left out: as transcribed from the BB02AD source available to us, its stated X
  # misses its own equation by 9.9 in the (3,3) entry, so it cannot serve as a closed-form reference.
  eps = mp.mpf("1e7")
  q = M([[9, 6], [6, 4]])
  yield ("DAREX 2.1", "Laub 1979, Ex.2: uncontrollable-unobservable data (eps = 1e7)",
         M([[4, 3], [-4.5, -3.5]]), M([[1], [-1]]), q, M([[eps]]), (1 + mp.sqrt(1 + 4 * eps)) / 2 * q)
  yield ("DAREX 2.3", "increasingly bad scaled system as eps -> oo (eps = 1e7)", M([[0, eps], [0, 0]]),
         M([[0], [1]]), eye(2), M([[1]]), diag([1, 1 + eps ** 2]))
  U = eye(3) - mp.mpf(2) / 3 * ones(3, 3)
  yield ("DAREX 2.4", "Petkov et al. 1989: increasingly bad scaling as eps -> oo (eps = 1e7)",
         U * diag([0, 1, 3]) * U, eye(3), eps * eye(3), eps * eye(3),
         eps * (U * diag([1, (1 + mp.sqrt(5)) / 2, (9 + mp.sqrt(85)) / 2]) * U))
  tau, dd, kk, r = mp.mpf("1e9"), mp.mpf(1), mp.mpf(1), mp.mpf("0.25")
  temp = dd / tau
  beta = kk * temp
  alpha = 1 - temp
  A = zeros(4, 4)
  A[0, 0] = alpha
  for i in range(1, 4):
    A[i, i - 1] = 1
  B = zeros(4, 1)
  B[0, 0] = beta
  Q = zeros(4, 4)
  Q[3, 3] = 1
  X = eye(4)
  t = r * (alpha + 1) * (alpha - 1) + beta ** 2
  X[0, 0] = (t + mp.sqrt(t * t + 4 * beta ** 2 * r)) / 2 / beta ** 2
  yield ("DAREX 2.5", "Pappas et al. 1980: process control of paper machine (tau = 1e9)", A, B, Q, M([[r]]), X)
  for n in (2, 8, 64):
    A = zeros(n, n)
    for i in range(n - 1):
      A[i, i + 1] = 1
    B = zeros(n, 1)
    B[n - 1, 0] = 1
    yield ("DAREX 4.1 (n=%d)" % n, "Pappas et al. 1980, Ex.3", A, B, eye(n), M([[1]]),
           diag(list(range(1, n + 1))))


def to_rows(m):
  return [[float(m[i, j]) for j in range(m.cols)] for i in range(m.rows)]


def slug(example_id):
  return example_id.lower().replace(" ", "_").replace("(", "").replace(")", "").replace("=", "").replace(".", "_")


def generate(out_dir):
  """Writes one problem file per example plus manifest.json; returns the manifest."""
  os.makedirs(out_dir, exist_ok=True)
  manifest = []
  for discrete, gen in ((False, carex), (True, darex)):
    for example_id, title, A, B, Q, R, X in gen():
      res = (dare_residual if discrete else care_residual)(A, B, Q, R, X)
      rel = fro(res) / max(fro(X), mp.mpf(1))
      if rel > CLOSED_FORM_SELF_CHECK_TOLERANCE:
        raise SystemExit("riccati_examples: closed form of %s fails its own equation (relative %s)"
                         % (example_id, mp.nstr(rel, 3)))
      problem = {"A": to_rows(A), "B": to_rows(B), "Q": to_rows(Q), "R": to_rows(R)}
      path = os.path.join(out_dir, slug(example_id) + ".json")
      with open(path + ".tmp", "w") as f:
        json.dump(problem, f)
        f.write("\n")
      os.replace(path + ".tmp", path)
      manifest.append({"id": example_id, "title": title, "discrete": discrete, "n": A.rows, "m": B.cols,
                       "problem": path, "X_exact": to_rows(X)})
  with open(os.path.join(out_dir, "manifest.json"), "w") as f:
    json.dump(manifest, f, indent=1)
  return manifest


if __name__ == "__main__":
  out = sys.argv[1] if len(sys.argv) > 1 else "riccati_problems"
  for e in generate(out):
    print(e["id"], e["n"], e["problem"])
