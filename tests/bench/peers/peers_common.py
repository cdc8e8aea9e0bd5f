"""Shared scoring for the peer comparison: Riccati residuals and identification fit, computed the same
way for every tool's answer so the columns are comparable (no tool is scored by its own report)."""
import numpy as np
import scipy.linalg

# Errors below the unit roundoff are floored here for the ratios only, so an exact answer (0 error) does
# not turn a ratio into 0 or infinity; the tables print the unfloored values.
UNIT_ROUNDOFF = 2.0 ** -53


def riccati_relative_residual(A, B, Q, R, S, X, discrete, G=None):
  """||Res(X)||_F / (sum of the Frobenius norms of the terms), evaluated in 80-bit long double so the
  evaluation's own rounding stays below what is being measured.

  continuous: Res = Q + A'X + XA - (XB + S) R^-1 (B'X + S')       G form: Q + A'X + XA - X G X
  discrete:   Res = A'XA - X - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q
                                                                  G form: A'X (I + G X)^-1 A - X + Q
  """
  ld = np.longdouble
  A, Q, X = (np.asarray(m, dtype=ld) for m in (A, Q, X))
  n = A.shape[0]
  # X is scored as given: a non-symmetric answer is penalized, not repaired.
  if G is not None:
    G = np.asarray(G, dtype=ld)
    if discrete:
      AXA = A.T @ X @ _ld_solve(np.eye(n, dtype=ld) + G @ X, A)
      res = AXA - X + Q
      scale = _fro(AXA) + _fro(X) + _fro(Q)
    else:
      AX = A.T @ X
      term = X @ G @ X
      res = Q + AX + X @ A - term
      scale = _fro(Q) + 2 * _fro(AX) + _fro(term)
    return float(_fro(res) / scale) if scale > 0 else float(_fro(res))
  B, R = np.asarray(B, dtype=ld), np.asarray(R, dtype=ld)
  S = np.zeros(B.shape, dtype=ld) if S is None else np.asarray(S, dtype=ld)
  if discrete:
    AXA = A.T @ X @ A
    F = A.T @ X @ B + S
    W = R + B.T @ X @ B
    term = F @ _ld_solve(W, F.T)
    res = AXA - X - term + Q
    scale = _fro(AXA) + _fro(X) + _fro(term) + _fro(Q)
  else:
    AX = A.T @ X
    F = X @ B + S
    term = F @ _ld_solve(R, F.T)
    res = Q + AX + X @ A - term
    scale = _fro(Q) + 2 * _fro(AX) + _fro(term)
  return float(_fro(res) / scale) if scale > 0 else float(_fro(res))


def _fro(m):
  return np.sqrt(np.sum(m * m))


def _ld_solve(W, rhs):
  """Solves W Z = rhs in long double (Gaussian elimination with partial pivoting; W is small)."""
  W = W.copy()
  Z = rhs.copy()
  n = W.shape[0]
  for k in range(n):
    p = k + int(np.argmax(np.abs(W[k:, k])))
    if W[p, k] == 0:
      return np.full(rhs.shape, np.nan, dtype=W.dtype)
    if p != k:
      W[[k, p]] = W[[p, k]]
      Z[[k, p]] = Z[[p, k]]
    for i in range(k + 1, n):
      f = W[i, k] / W[k, k]
      W[i, k:] -= f * W[k, k:]
      Z[i] -= f * Z[k]
  for k in range(n - 1, -1, -1):
    Z[k] = (Z[k] - W[k, k + 1:] @ Z[k + 1:]) / W[k, k]
  return Z


def relative_error(X, X_exact):
  X = np.asarray(X, dtype=float)
  X_exact = np.asarray(X_exact, dtype=float)
  return float(np.linalg.norm(X - X_exact) / np.linalg.norm(X_exact))


def relative_difference(K, K_ref):
  K = np.atleast_2d(np.asarray(K, dtype=float))
  K_ref = np.atleast_2d(np.asarray(K_ref, dtype=float))
  if K.shape != K_ref.shape:
    if K.T.shape == K_ref.shape:
      K = K.T
    else:
      return float("nan")
  return float(np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref))


def zoh(A, B, Ts):
  n, m = A.shape[0], B.shape[1]
  M = np.zeros((n + m, n + m))
  M[:n, :n] = A
  M[:n, n:] = B
  E = scipy.linalg.expm(M * Ts)
  return E[:n, :n], E[:n, n:]


def simulation_fit(A, B, C, D, u, y):
  """Fit percent of the simulated (not predicted) output, 100 (1 - ||y - yhat|| / ||y - mean y||) per
  output, with the initial state estimated by least squares on the same record (interfaces.md's
  definition). Returns (fits, stable)."""
  A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
  u = np.asarray(u, dtype=float).reshape(len(u), -1)
  y = np.asarray(y, dtype=float).reshape(len(y), -1)
  N, n = len(u), A.shape[0]
  p = C.shape[0]
  if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
    return [float("nan")] * p, False  # e.g. a d2c/c2d round trip that failed inside the peer
  stable = bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0) if n else True
  x = np.zeros(n)
  yz = np.empty((N, p))
  O = np.empty((N, p, n))
  Ak = np.eye(n)
  Bu = u @ B.T
  Du = u @ D.T
  for k in range(N):
    yz[k] = C @ x + Du[k]
    x = A @ x + Bu[k]
    O[k] = C @ Ak
    Ak = A @ Ak
    if not np.all(np.isfinite(Ak)):
      return [float("nan")] * p, False
  x0, *_ = np.linalg.lstsq(O.reshape(N * p, n), (y - yz).reshape(N * p), rcond=None)
  yhat = yz + (O.reshape(N * p, n) @ x0).reshape(N, p)
  fits = [float(100.0 * (1.0 - np.linalg.norm(y[:, j] - yhat[:, j]) / np.linalg.norm(y[:, j] - y[:, j].mean())))
          for j in range(p)]
  return fits, stable


POOR_EXCITATION_RELATIVE_POWER = 1e-2  # identify/validation.h kPoorExcitationRelativePower


def welch_segment(n, min_segments=4):
  """identify/validation.cc WelchSegment: largest power of two (32 .. 2^15) giving at least
  min_segments half-overlapping segments, never more than n."""
  nfft = 32
  while nfft * 2 <= 32768 and (n - 2 * nfft) // nfft + 1 >= min_segments:
    nfft *= 2
  return min(nfft, n)


def uncovered_power_fraction(est_u, val_u):
  """Share of the validation input's power (scipy.signal.welch, Hann, 50 % overlap, bins above DC)
  in bins where the estimation input's power is below 1 % of its peak; the worst input column.
  The same definition as vsds identify's coverage check, computed independently (SciPy's FFT and
  averaging), so the report can show both."""
  import scipy.signal
  est_u = np.asarray(est_u, dtype=float).reshape(len(est_u), -1)
  val_u = np.asarray(val_u, dtype=float).reshape(len(val_u), -1)
  nfft = min(welch_segment(len(est_u)), welch_segment(len(val_u)))
  worst = 0.0
  for k in range(est_u.shape[1]):
    _, pe = scipy.signal.welch(est_u[:, k] - est_u[:, k].mean(), window="hann", nperseg=nfft,
                               noverlap=nfft // 2, detrend=False)
    _, pv = scipy.signal.welch(val_u[:, k] - val_u[:, k].mean(), window="hann", nperseg=nfft,
                               noverlap=nfft // 2, detrend=False)
    pe, pv = pe[1:], pv[1:]
    if pv.sum() <= 0 or pe.max() <= 0:
      continue
    poor = pe < POOR_EXCITATION_RELATIVE_POWER * pe.max()
    worst = max(worst, float(pv[poor].sum() / pv.sum()))
  return worst


def least_squares_bd(A, C, u, y, fit_d=True):
  """B and D that minimize the simulation error for given (A, C) on one record, with the initial
  state estimated jointly (linear least squares: y = Σ_ik B_ik·y_ik + Σ_jk D_jk·u_k e_j + O x0)."""
  A, C = np.atleast_2d(A), np.atleast_2d(C)
  u = np.asarray(u, dtype=float).reshape(len(u), -1)
  y = np.asarray(y, dtype=float).reshape(len(y), -1)
  N, n, m, p = len(u), A.shape[0], u.shape[1], C.shape[0]
  cols = []
  for i in range(n):  # response to a unit entry B[i, k]
    for k in range(m):
      x = np.zeros(n)
      r = np.empty((N, p))
      for t in range(N):
        r[t] = C @ x
        x = A @ x
        x[i] += u[t, k]
      cols.append(r.reshape(-1))
  if fit_d:
    for j in range(p):
      for k in range(m):
        r = np.zeros((N, p))
        r[:, j] = u[:, k]
        cols.append(r.reshape(-1))
  O = np.empty((N, p, n))
  Ak = np.eye(n)
  for t in range(N):
    O[t] = C @ Ak
    Ak = A @ Ak
  Phi = np.column_stack(cols + [O.reshape(N * p, n)])
  th, *_ = np.linalg.lstsq(Phi, y.reshape(-1), rcond=None)
  B = th[:n * m].reshape(n, m)
  D = th[n * m:n * m + p * m].reshape(p, m) if fit_d else np.zeros((p, m))
  return B, D
