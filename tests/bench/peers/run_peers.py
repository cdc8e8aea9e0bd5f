#!/usr/bin/python3
"""vsds side by side with Octave (control package, SLICOT inside) and SciPy, on identical input files.

    /usr/bin/python3 tests/bench/peers/run_peers.py            (or: cmake --build build --target peers)

Writes reports/benchmarks.md. Installs the peers if missing (as root: apt-get install -y octave
octave-control python3-scipy). Never part of vsds or of its test suite.

How timings are taken (so the columns compare like with like):
  * Octave and SciPy each run as ONE long-lived process (peers_octave_server.m, peers_scipy_server.py)
    started before the first row; requests go over a pipe, so interpreter start-up, `pkg load control`
    and imports are paid once and never timed. Each figure is the median of repeated calls timed inside
    that process (tic/toc, time.perf_counter) around the call only.
  * vsds: in-process too when the C++ timer (build/bench/vsds_peers_timer, built from
    tests/bench/peers/vsds_peers_timer.cc when the vsds libraries it calls exist) is there; otherwise
    repeated runs of the `vsds` CLI with the process start-up (median of `vsds --version` runs taken
    right before) subtracted, which is stated per row.
  * Within each row the tools run back to back (vsds, Octave, SciPy, then the next row), so slow drift
    of a shared machine hits all three alike.
"""
import argparse
import datetime
import glob
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import peers_common as pc  # noqa: E402
import riccati_examples  # noqa: E402

REPO = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
NOT_AVAILABLE = "vsds side not available yet"
# system.md section 5 / interfaces.md: gains must agree with Octave to this relative Frobenius norm.
GAIN_AGREEMENT_TOLERANCE = 1e-9


# ----------------------------------------------------------------------------------------------------
# Peers: installation and the two long-lived servers
# ----------------------------------------------------------------------------------------------------
def ensure_peers(skip_install):
  def have():
    ok_oct = shutil.which("octave") is not None and subprocess.run(
        ["octave", "--no-gui", "-q", "--no-window-system", "--eval", "pkg load control"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode in (0, 1) and subprocess.run(
        ["octave", "--no-gui", "-q", "--no-window-system", "--eval",
         "pkg load control; exit(isempty(which('care')))"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0
    ok_py = subprocess.run(["/usr/bin/python3", "-c", "import scipy.linalg, numpy"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0
    return ok_oct and ok_py
  if have():
    return
  cmd = ["apt-get", "install", "-y", "octave", "octave-control", "python3-scipy"]
  if skip_install or os.geteuid() != 0:
    sys.exit("run_peers: Octave+control or SciPy missing; as root run: apt-get update && " + " ".join(cmd))
  env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
  subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
  subprocess.run(cmd, check=True, env=env)
  if not have():
    sys.exit("run_peers: peers still unusable after installing them")


class Peer:
  """One long-lived tool process answering JSON requests line by line."""

  def __init__(self, name, argv, log_path):
    self.name = name
    self.log = open(log_path, "w")
    self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log,
                                 text=True, bufsize=1, cwd=HERE)

  def ask(self, req):
    # The blank line matters: Octave's fgetl(stdin) reads one character past the newline before it
    # returns, so without a following character it would block until the next request.
    self.proc.stdin.write(json.dumps(req) + "\n\n")
    self.proc.stdin.flush()
    while True:
      line = self.proc.stdout.readline()
      if not line:
        raise RuntimeError("%s server died (log: %s)" % (self.name, self.log.name))
      if line.startswith("@@PEERS "):
        return json.loads(line[len("@@PEERS "):])

  def close(self):
    try:
      self.proc.stdin.write('{"op":"quit"}\n')
      self.proc.stdin.close()
      self.proc.wait(timeout=30)
    except Exception:  # noqa: BLE001 - best effort at exit
      self.proc.kill()
    self.log.close()


# ----------------------------------------------------------------------------------------------------
# vsds side
# ----------------------------------------------------------------------------------------------------
class Vsds:
  def __init__(self, binary, timer, work):
    self.binary = binary
    self.timer = timer if timer and os.path.exists(timer) else None
    self.work = work

  def run(self, args, timeout=600):
    t0 = time.perf_counter()
    p = subprocess.run([self.binary] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                       timeout=timeout)
    return p.returncode, p.stdout, p.stderr, time.perf_counter() - t0

  @property
  def built(self):
    """True when the vsds binary exists; without it every vsds column stays empty."""
    return os.path.exists(self.binary)

  def startup_s(self, repeats=15):
    times = [self.run(["--version"])[3] for _ in range(repeats)]
    return statistics.median(times)

  def timed_cli(self, args, repeats, budget_s=2.0):
    """Median wall time of repeated CLI runs minus the process start-up measured just before."""
    startup = self.startup_s()
    times = []
    t0 = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - t0 < budget_s and len(times) < 5 * repeats):
      rc, _, err, dt = self.run(args)
      if rc != 0:
        raise RuntimeError(err.strip())
      times.append(dt)
    return max(statistics.median(times) - startup, 0.0), startup, len(times)

  def timer_request(self, req):
    """In-process timings from the C++ timer (one request per process; it repeats internally)."""
    p = subprocess.run([self.timer], input=json.dumps(req), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=600)
    if p.returncode != 0:
      raise RuntimeError(p.stderr.strip())
    return json.loads(p.stdout)


# ----------------------------------------------------------------------------------------------------
# formatting helpers
# ----------------------------------------------------------------------------------------------------
def fmt_e(v):
  if v is None:
    return "—"
  if isinstance(v, float) and np.isnan(v):
    return "nan"
  return "%.1e" % v


def fmt_t(seconds):
  if seconds is None:
    return "—"
  if seconds < 1e-3:
    return "%.1f µs" % (seconds * 1e6)
  if seconds < 1:
    return "%.2f ms" % (seconds * 1e3)
  return "%.2f s" % seconds


def ratio(a, b, floor=0.0):
  """a / b with both floored at `floor`; '—' when either is missing."""
  if a is None or b is None or (isinstance(a, float) and np.isnan(a)) or (isinstance(b, float) and np.isnan(b)):
    return "—"
  a, b = max(a, floor), max(b, floor)
  if b == 0:
    return "—"
  return "%.2g" % (a / b)


def md_table(header, rows):
  out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
  out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
  return "\n".join(out)


def write_json(path, obj):
  with open(path + ".tmp", "w") as f:
    json.dump(obj, f)
    f.write("\n")
  os.replace(path + ".tmp", path)


def rows_of(m):
  return np.atleast_2d(np.asarray(m, dtype=float)).tolist()


# ----------------------------------------------------------------------------------------------------
# Riccati: CAREX / DAREX accuracy and solve time
# ----------------------------------------------------------------------------------------------------
# (family, n) of the solve-time rows: n = 2, 8, 64 for each equation.
TIMING_EXAMPLES = (("CAREX 1.1", 2), ("CAREX 3.2", 8), ("CAREX 3.2", 64), ("DAREX 4.1", 2), ("DAREX 4.1", 8),
                   ("DAREX 4.1", 64))


def load_problem_matrices(path):
  """(A, B, Q, R, S, G) of a vsds riccati problem file; B, R None in G form."""
  with open(path) as f:
    p = json.load(f)
  A = np.array(p["A"], dtype=float)
  Q = np.array(p["Q"], dtype=float)
  if "B" not in p:
    return A, None, Q, None, None, np.array(p["G"], dtype=float)
  B = np.array(p["B"], dtype=float).reshape(A.shape[0], -1)
  R = np.array(p["R"], dtype=float).reshape(B.shape[1], B.shape[1])
  S = np.array(p["S"], dtype=float).reshape(B.shape) if "S" in p else None
  return A, B, Q, R, S, None


def family_of(text):
  m = re.match(r"\s*((?:CAREX|DAREX) \d+\.\d+)", text)
  return m.group(1) if m else text


def riccati_manifest(problems_dir, notes):
  """The repository's problem set (data/riccati/*.json with X_exact, from the riccati stage) where it
  exists, completed by the examples riccati_examples.py generates (BB01AD/BB02AD defaults) that the
  repository set does not already cover with the same example and size."""
  generated = riccati_examples.generate(problems_dir)
  for g in generated:
    g["family"] = family_of(g["id"])
    g["origin"] = "generated"
  repo = []
  for path in sorted(glob.glob(os.path.join(REPO, "data", "riccati", "*.json"))):
    with open(path) as f:
      p = json.load(f)
    if "X_exact" not in p:
      continue
    source = p.get("source", p.get("name", os.path.basename(path)))
    fam = family_of(source)
    n = len(p["A"])
    label = fam + (" (n=%d)" % n if fam in ("CAREX 3.2", "DAREX 4.1") else "")
    if "parameter" in p:
      label += " (%s = %g)" % ("eps", p["parameter"])
    repo.append({"id": label, "family": fam, "title": source, "discrete": bool(p.get("discrete", False)),
                 "n": n, "problem": path, "X_exact": p["X_exact"], "origin": "data/riccati"})
  covered = {(r["family"], r["n"]) for r in repo}
  merged = repo + [g for g in generated if (g["family"], g["n"]) not in covered]
  merged.sort(key=lambda e: (e["discrete"], e["family"], e["n"]))
  if repo:
    notes.append("Riccati problems: %d from the repository's data/riccati/ set, %d generated by "
                 "tests/bench/peers/riccati_examples.py (BB01AD/BB02AD definitions and default parameters, "
                 "closed forms checked at 50 digits) for the examples and sizes that set lacks." % (
                     len(repo), len(merged) - len(repo)))
  else:
    notes.append("Riccati problems: all generated by tests/bench/peers/riccati_examples.py (BB01AD/BB02AD "
                 "definitions and default parameters, closed forms checked at 50 digits); data/riccati/ "
                 "is not on this branch yet.")
  return merged


def cli_error(err, rc):
  """The last stderr line without the 'vsds: error: ' prefix."""
  lines = [l for l in err.strip().splitlines() if l.strip() and not l.startswith("Run with --help")]
  line = (lines or ["exit status %d" % rc])[-1]
  return re.sub(r"^vsds: error: (\w+: )?", "", line)


def vsds_riccati(vsds, problem, discrete, want_time, budget_s):
  args = ["riccati", "--problem", problem] + (["--discrete"] if discrete else [])
  rc, out, err, _ = vsds.run(args)
  if rc != 0:
    return {"ok": False, "error": cli_error(err, rc)}
  ans = json.loads(out)
  res = {"ok": True, "X": ans["X"], "K": ans.get("K")}
  if want_time:
    if vsds.timer:
      t = vsds.timer_request({"op": "riccati", "problem": problem, "discrete": discrete, "budget_s": budget_s})
      res.update(time_s=t["time_s"], timing="in-process (vsds_peers_timer)")
    else:
      t, startup, n = vsds.timed_cli(args, repeats=15)
      res.update(time_s=t, timing="CLI minus start-up %.2f ms (%d runs)" % (startup * 1e3, n))
  return res


def riccati_section(vsds, octave, scipy_peer, problems_dir, budget_s, notes):
  manifest = riccati_manifest(problems_dir, notes)
  have_vsds = vsds.built
  results = []
  for ex in manifest:
    A, B, Q, R, S, G = load_problem_matrices(ex["problem"])
    want_time = (ex["family"], ex["n"]) in TIMING_EXAMPLES
    row = {"example": ex, "tools": {}}
    req = {"op": "riccati", "problem": ex["problem"], "discrete": ex["discrete"],
           "budget_s": budget_s if want_time else 0.0, "max_repeats": 5000 if want_time else 5}
    answers = {
        "vsds": vsds_riccati(vsds, ex["problem"], ex["discrete"], want_time, budget_s) if have_vsds else None,
        "Octave": octave.ask(req),
        "SciPy": scipy_peer.ask(req),
    }
    for tool, a in answers.items():
      if a is None:
        row["tools"][tool] = None
        continue
      if not a.get("ok"):
        row["tools"][tool] = {"error": a.get("error", "failed")}
        continue
      X = np.array(a["X"], dtype=float)
      row["tools"][tool] = {
          "rel_error": pc.relative_error(X, ex["X_exact"]),
          "rel_residual": pc.riccati_relative_residual(A, B, Q, R, S, X, ex["discrete"], G),
          "time_s": a.get("time_s") if want_time else None, "timing": a.get("timing")}
    results.append(row)
    print("  %-18s %s" % (ex["id"], "  ".join(
        "%s %s" % (t, fmt_e(v["rel_error"]) if v and "rel_error" in v else ("n/a" if v is None else "refused"))
        for t, v in row["tools"].items())), flush=True)
  return results, have_vsds


def render_riccati(results, have_vsds):
  lines = []
  acc_rows = []
  for row in results:
    ex = row["example"]
    cells = ["%s%s (%s, n=%d)" % (ex["id"], "" if ex["origin"] == "generated" else " ᴿ",
                                  "DARE" if ex["discrete"] else "CARE", ex["n"])]
    errs = {}
    for tool in ("vsds", "Octave", "SciPy"):
      v = row["tools"][tool]
      if v is None:
        cells.append(NOT_AVAILABLE)
      elif "error" in v:
        cells.append("refused: " + v["error"][:110].replace("|", "/"))
      else:
        errs[tool] = v["rel_error"]
        cells.append("%s / %s" % (fmt_e(v["rel_error"]), fmt_e(v["rel_residual"])))
    cells.append(ratio(errs.get("vsds"), errs.get("Octave"), pc.UNIT_ROUNDOFF))
    cells.append(ratio(errs.get("vsds"), errs.get("SciPy"), pc.UNIT_ROUNDOFF))
    acc_rows.append(cells)
  lines.append(md_table(["example", "vsds err / resid", "Octave care/dare err / resid",
                         "SciPy err / resid", "err vsds÷Octave", "err vsds÷SciPy"], acc_rows))
  lines.append("")
  lines.append("err = ‖X − X_exact‖_F / ‖X_exact‖_F; resid = ‖Res(X)‖_F / (sum of the norms of the terms of "
               "the equation), evaluated in 80-bit long double. Ratios floor both errors at the unit "
               "roundoff 1.1e-16; ≤ 1 means vsds is at least as accurate. ᴿ: problem file from the repository's "
               "data/riccati/ set (its own parameter); the others are generated with the BB01AD/BB02AD default "
               "parameters. G-form files are handed to Octave and SciPy as B = V·√Λ from G's eigendecomposition "
               "with R = I (vsds reads G directly). CAREX 2.5 at its default eps = 0 is a boundary case: the "
               "closed loop of X_exact has its eigenvalues exactly at ±i, so in exact arithmetic there is no "
               "stabilizing solution and every tool \"solves\" it only through rounding (vsds reports a "
               "stability margin of ~1e-9 for it); its row measures agreement with the closed form, not a "
               "well-posed solve.")
  lines.append("")
  t_rows = []
  for row in results:
    ex = row["example"]
    if (ex["family"], ex["n"]) not in TIMING_EXAMPLES:
      continue
    v, o, s = (row["tools"][t] for t in ("vsds", "Octave", "SciPy"))
    tv = v.get("time_s") if v and "error" not in v else None
    to = o.get("time_s") if o and "error" not in o else None
    ts = s.get("time_s") if s and "error" not in s else None
    t_rows.append(["%s n=%d (%s)" % ("DARE" if ex["discrete"] else "CARE", ex["n"], ex["id"]),
                   NOT_AVAILABLE if v is None else fmt_t(tv), fmt_t(to), fmt_t(ts),
                   ratio(to, tv), ratio(ts, tv), (v or {}).get("timing") or ("—" if v else "")])
  lines.append(md_table(["solve", "vsds", "Octave", "SciPy", "Octave÷vsds", "SciPy÷vsds", "vsds timing"],
                        t_rows))
  lines.append("")
  lines.append("Medians of repeated solves (each tool repeats for ~%s per problem, at least 5 calls). A ratio "
               "above 1 means vsds is faster; below 1, slower.")
  return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------
# LQR / LQE gains of the two drive models
# ----------------------------------------------------------------------------------------------------
# system.md section 3: the source prototype's identified drive models (continuous, V -> N or N·m).
SYSTEM_MD_DRIVE_MODELS = {
    "plunge": {"A": [[-8.791, 364], [-273.8, -165.9]], "B": [[45.5], [29.19]], "C": [[25.53, 3.903]], "D": [[0]]},
    "pitch": {"A": [[18.67, -464], [429.1, -716.3]], "B": [[5823], [7501]], "C": [[0.4412, -0.0669]], "D": [[0]]},
}
# interfaces.md's example design (vsds.design/1): the weights vsds synthesize applies by default.
DESIGN_WEIGHTS = {"output_weight": 0.1, "integral_weight": 10.0, "input_weight": 1.0, "process_noise": 100.0,
                  "measurement_noise": 1.0, "uie_state_weight": 1e5, "uie_output_weight": 1.0}


def drive_models(notes):
  """The models from data/models/ (vsds.model/1) when the synthesis stage has committed them, otherwise
  the system.md table itself (the same numbers)."""
  models = {}
  for dof in ("plunge", "pitch"):
    path = os.path.join(REPO, "data", "models", dof + ".json")
    if os.path.exists(path):
      with open(path) as f:
        m = json.load(f)
      models[dof] = {k: m[k] for k in ("A", "B", "C", "D")}
      models[dof]["source"] = os.path.relpath(path, REPO)
    else:
      models[dof] = dict(SYSTEM_MD_DRIVE_MODELS[dof], source="system.md section 3 table")
  notes.append("Drive models: " + "; ".join("%s from %s" % (d, m["source"]) for d, m in models.items()) + ".")
  return models


def gain_problems(models, out_dir):
  """Writes, per DOF, the three Riccati designs vsds synthesize makes (interfaces.md), each as one file
  that every tool reads: LQI regulator, Kalman gain (dual), UIE gain K_v on the pair (A - L C, C) (dual)."""
  import scipy.linalg
  w = DESIGN_WEIGHTS
  problems = []
  for dof, m in models.items():
    A, B, C, D = (np.array(m[k], dtype=float) for k in ("A", "B", "C", "D"))
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 1))], [-C, np.zeros((1, 1))]])
    Ba = np.vstack([B, -D])
    Qa = np.block([[w["output_weight"] * C.T @ C, np.zeros((n, 1))],
                   [np.zeros((1, n)), w["integral_weight"] * np.eye(1)]])
    Ra = w["input_weight"] * np.eye(1)
    p = os.path.join(out_dir, dof + "_lqi.json")
    write_json(p, {"A": rows_of(Aa), "B": rows_of(Ba), "Q": rows_of(Qa), "R": rows_of(Ra)})
    problems.append({"dof": dof, "design": "LQI regulator [Kx Kw]", "kind": "lqr", "problem": p})
    # Kalman: A P + P A' - P C' Rn^-1 C P + Qn = 0  <=>  CARE of (A', C', Qn, Rn); L = K'.
    Qn = w["process_noise"] * np.eye(n)
    Rn = w["measurement_noise"] * np.eye(1)
    p = os.path.join(out_dir, dof + "_kalman_dual.json")
    write_json(p, {"A": rows_of(A.T), "B": rows_of(C.T), "Q": rows_of(Qn), "R": rows_of(Rn)})
    pe = os.path.join(out_dir, dof + "_kalman_lqe.json")
    write_json(pe, {"A": rows_of(A), "G": rows_of(np.eye(n)), "C": rows_of(C), "Qn": rows_of(Qn), "Rn": rows_of(Rn)})
    problems.append({"dof": dof, "design": "Kalman gain L", "kind": "lqe", "problem": p, "lqe": pe})
    # UIE: K_v from the Kalman-form design on (A - L C, C); L from SciPy here so the file is fixed input.
    P = scipy.linalg.solve_continuous_are(A.T, C.T, Qn, Rn)
    L = P @ C.T @ np.linalg.inv(Rn)
    Al = A - L @ C
    Qv = w["uie_state_weight"] * np.eye(n)
    Rv = w["uie_output_weight"] * np.eye(1)
    p = os.path.join(out_dir, dof + "_uie_dual.json")
    write_json(p, {"A": rows_of(Al.T), "B": rows_of(C.T), "Q": rows_of(Qv), "R": rows_of(Rv)})
    pe = os.path.join(out_dir, dof + "_uie_lqe.json")
    write_json(pe, {"A": rows_of(Al), "G": rows_of(np.eye(n)), "C": rows_of(C), "Qn": rows_of(Qv), "Rn": rows_of(Rv)})
    problems.append({"dof": dof, "design": "UIE gain K_v", "kind": "lqe", "problem": p, "lqe": pe})
  return problems


def gains_section(vsds, octave, scipy_peer, problems, have_vsds):
  rows = []
  for g in problems:
    if g["kind"] == "lqr":
      o = octave.ask({"op": "lqr", "problem": g["problem"]})
      ko = o.get("K") if o.get("ok") else None
    else:
      o = octave.ask({"op": "lqe", "problem": g["lqe"]})
      ko = np.array(o["L"]).T.tolist() if o.get("ok") else None  # compare as K = L'
    s = scipy_peer.ask({"op": "riccati", "problem": g["problem"], "discrete": False, "budget_s": 0.0,
                        "max_repeats": 5})
    ks = s.get("K") if s.get("ok") else None
    kv, verr = None, None
    if have_vsds:
      v = vsds_riccati(vsds, g["problem"], False, False, 0.0)
      if v.get("ok") and v.get("K") is not None:
        kv = v["K"]
      else:
        verr = v.get("error", "no K in the output")
    rows.append({"g": g, "K_vsds": kv, "vsds_error": verr, "K_octave": ko,
                 "octave_error": None if o.get("ok") else o.get("error"), "K_scipy": ks})
  return rows


def render_gains(rows, have_vsds):
  out = []
  for r in rows:
    g = r["g"]
    kv, ko, ks = r["K_vsds"], r["K_octave"], r["K_scipy"]
    d_vo = pc.relative_difference(kv, ko) if kv is not None and ko is not None else None
    d_so = pc.relative_difference(ks, ko) if ks is not None and ko is not None else None
    if not have_vsds:
      vcell, verdict = NOT_AVAILABLE, "—"
    elif kv is None:
      vcell, verdict = "failed: " + (r["vsds_error"] or "")[:60], "FAIL"
    else:
      vcell = np.array2string(np.array(kv).ravel(), precision=10, separator=", ")
      verdict = "yes" if d_vo is not None and d_vo <= GAIN_AGREEMENT_TOLERANCE else "NO"
    out.append(["%s: %s" % (g["dof"], g["design"]), vcell,
                np.array2string(np.array(ko).ravel(), precision=10, separator=", ") if ko is not None
                else "failed: " + str(r["octave_error"]), fmt_e(d_vo), fmt_e(d_so), verdict])
  return (md_table(["DOF: design", "vsds gain", "Octave lqr/lqe gain", "‖vsds−Octave‖/‖Octave‖",
                    "‖SciPy−Octave‖/‖Octave‖", "agrees to 1e-9"], out) +
          "\n\nGains compared as the Riccati gain K (for the observer designs K = Lᵀ); all tools read the same "
          "problem files (weights of interfaces.md's example design: LQI output 0.1, integral 10, input 1; "
          "Kalman process 100·I, measurement 1; UIE state 1e5·I, output 1).")


# ----------------------------------------------------------------------------------------------------
# Identification: DaISy sets and a 200 000-sample chirp log
# ----------------------------------------------------------------------------------------------------
# Splits, orders and block rows of ../shared/data/benchmarks/README.md (its helper-computed baseline).
# ballbeam: the README records that plain n4sid gives unstable models there: the plant is open-loop
# unstable (integrating), measured in closed loop. A user who knows that passes --allow-unstable to
# vsds (its structures are stable otherwise), so the row compares the same model class.
DAISY_SETS = [
    {"name": "ballbeam", "file": "ballbeam.dat", "split": 500, "inputs": [1], "outputs": [2], "orders": [2, 3, 4],
     "s": 15, "vsds_args": ["--allow-unstable"]},
    # The same record with vsds's prediction-error fit (issue 18): output error is biased on closed-loop
    # data; the innovations model is scored like every other row (simulation fit on the validation part).
    {"name": "ballbeam_innovations", "file": "ballbeam.dat", "split": 500, "inputs": [1], "outputs": [2],
     "orders": [2, 3, 4], "s": 15, "vsds_args": ["--allow-unstable", "--noise-model", "innovations"]},
    {"name": "dryer", "file": "dryer.dat", "split": 500, "inputs": [1], "outputs": [2], "orders": [2, 3, 4], "s": 15},
    {"name": "robot_arm", "file": "robot_arm.dat", "split": 512, "inputs": [1], "outputs": [2], "orders": [2, 4, 6],
     "s": 20},
    {"name": "flutter", "file": "flutter.dat", "split": 600, "inputs": [1], "outputs": [2], "orders": [2, 8], "s": 15},
    {"name": "CD_player_arm", "file": "CD_player_arm.dat", "split": 1024, "inputs": [1, 2], "outputs": [3, 4],
     "orders": [4], "s": 15},
]
CHIRP_SAMPLES = 200000
CHIRP_RATE_HZ = 10000.0
CHIRP_ORDER = 2
CHIRP_BLOCK_ROWS = 15


def mimo_summary(have):
  """The MIMO rows (several outputs) of the identification section for the summary: validation fit per
  output against n4sid's and both times."""
  parts = []
  for r in have:
    v, o = r["tools"]["vsds"], r["tools"].get("Octave n4sid", {})
    if len(v.get("val_fit", [])) < 2:
      continue
    fits = "/".join("%.1f" % x for x in v["val_fit"])
    ofits = "/".join("%.1f" % x for x in o["val_fit"]) if "val_fit" in o else "—"
    vt = "%.1f ms" % (1e3 * v["time_s"]) if v.get("time_s") else "—"
    ot = "%.1f ms" % (1e3 * o["time_s"]) if o.get("time_s") else "—"
    parts.append("%s n=%d validation %s %% (n4sid %s %%), time %s (n4sid %s)" % (
        r["case"]["name"], r["case"]["order"], fits, ofits, vt, ot))
  return "; MIMO rows: " + "; ".join(parts) if parts else ""


def prepare_daisy(shared, out_dir):
  """Removes each column's mean over the whole record (as the README's baseline did) and writes the
  estimation and validation parts as .dat files that vsds and Octave both read."""
  prepared = []
  for ds in DAISY_SETS:
    src = os.path.join(shared, "data", "benchmarks", ds["file"])
    if not os.path.exists(src):
      continue
    d = np.loadtxt(src)
    d = d - d.mean(axis=0)
    est = os.path.join(out_dir, ds["name"] + "_est.dat")
    val = os.path.join(out_dir, ds["name"] + "_val.dat")
    np.savetxt(est, d[:ds["split"]], fmt="%.17g")
    np.savetxt(val, d[ds["split"]:], fmt="%.17g")
    prepared.append(dict(ds, est=est, val=val, est_data=d[:ds["split"]], val_data=d[ds["split"]:],
                         rows=len(d)))
  return prepared


def read_csv_log(path):
  with open(path) as f:
    lines = [l for l in f if l.strip() and not l.startswith("#")]
  names = [c.strip() for c in lines[0].split(",")]
  data = np.array([[float(v) for v in l.split(",")] for l in lines[1:]])
  return names, data


def demean_csv_log(src, dst, columns):
  """Copies a log CSV with the named columns' means removed (metadata and header kept), so vsds and
  Octave both get data that needs no further preprocessing (vsds runs with --detrend none)."""
  with open(src) as f:
    all_lines = f.readlines()
  meta = [l for l in all_lines if l.startswith("#")]
  body = [l for l in all_lines if l.strip() and not l.startswith("#")]
  names = [c.strip() for c in body[0].split(",")]
  data = np.array([[float(v) for v in l.split(",")] for l in body[1:]])
  for c in columns:
    j = names.index(c)
    data[:, j] -= data[:, j].mean()
  with open(dst, "w") as f:
    f.writelines(meta + ["# run_peers: means of %s removed\n" % ",".join(columns), body[0]])
    for row in data:
      f.write(",".join("%.17g" % v for v in row) + "\n")
  return len(data)


def model_matrices(model_json):
  """(Ad, Bd, C, D) of a vsds.model/1 file, discretized by ZOH when continuous; plus its own fit block."""
  A, B, C, D = (np.atleast_2d(np.array(model_json[k], dtype=float)) for k in ("A", "B", "C", "D"))
  if model_json.get("time_domain", "continuous") == "continuous":
    return A, B, C, D, "continuous"
  return A, B, C, D, "discrete"


def score(A, B, C, D, est_u, est_y, val_u, val_y):
  fe, _ = pc.simulation_fit(A, B, C, D, est_u, est_y)
  fv, stable = pc.simulation_fit(A, B, C, D, val_u, val_y)
  return {"est_fit": fe, "val_fit": fv, "stable": stable}


def ident_case(vsds, octave, have_identify, case, repeats):
  """One identification row: vsds identify, Octave n4sid and moesp on the same files and order."""
  out = {"case": case, "tools": {}}
  eu, ey, vu, vy = case["est_u"], case["est_y"], case["val_u"], case["val_y"]
  # A data property, the same for every tool: how much of the validation input's power lies where
  # the estimation input is > 20 dB below its peak (the validation fit there is extrapolation).
  out["uncovered"] = pc.uncovered_power_fraction(eu, vu)
  Ts = case["sample_time"]
  if case.get("reuse_vsds"):
    out["tools"]["vsds"] = {"same_as_above": True}
  elif have_identify:
    model_path = os.path.join(vsds.work, "ident_%s_n%d.json" % (case["name"], case["order"]))
    args = ["identify", "--log", case["est"], "--validate", case["val"], "--order", str(case["order"]),
            "--out", model_path]
    args += case["vsds_args"]
    rc, so, se, _ = vsds.run(args)
    if rc != 0:
      out["tools"]["vsds"] = {"error": cli_error(se, rc)}
    else:
      with open(model_path) as f:
        mj = json.load(f)
      A, B, C, D, domain = model_matrices(mj)
      if domain == "continuous":
        A, B = pc.zoh(A, B, Ts)
      r = score(A, B, C, D, eu, ey, vu, vy)
      r["own_fit"] = mj.get("fit", {})
      r["domain"] = domain
      val_diag = mj.get("identification", {}).get("validation", [])
      if val_diag and "input_coverage" in val_diag[0]:
        r["uncovered"] = val_diag[0]["input_coverage"]["uncovered_power_fraction"]
      try:
        if vsds.timer:
          va = case["vsds_args"]
          t = vsds.timer_request({
              "op": "ident", "est": case["est"], "val": case["val"],
              "inputs": [str(x) for x in case["oct_in"]], "outputs": [str(x) for x in case["oct_out"]],
              "sample_time": case["sample_time"] if case["format"] == "dat" else None,
              "order": case["order"], "discrete": "discrete" in va, "block_rows": case["s"],
              "fit_d": "--fit-d" in va, "allow_unstable": "--allow-unstable" in va,
              "noise_model": va[va.index("--noise-model") + 1] if "--noise-model" in va else "output-error",
              "repeats": repeats})
          r["time_s"] = t["time_s"]
          r["timing"] = "in-process (vsds_peers_timer), %d runs" % t["repeats"]
          # The timed runs must be the run scored above (same options, same data).
          own = mj.get("fit", {}).get("validation_percent")
          if isinstance(own, (int, float)) and abs(own - t["validation_percent"]) > 1e-6:
            raise RuntimeError("vsds_peers_timer's identification differs from the CLI's "
                               "(validation %.6f vs %.6f %%)" % (t["validation_percent"], own))
        else:
          t, startup, n = vsds.timed_cli(args, repeats=repeats, budget_s=0.0)
          r["time_s"] = t
          r["timing"] = "CLI minus start-up %.1f ms, %d runs" % (startup * 1e3, n)
      except RuntimeError as e:
        r["time_s"] = None
        r["timing"] = str(e)
      out["tools"]["vsds"] = r
  else:
    out["tools"]["vsds"] = None
  for method in ("n4sid", "moesp"):
    req = {"op": "ident", "est": case["est"], "format": case["format"], "input": case["oct_in"],
           "output": case["oct_out"], "order": case["order"], "s": case["s"], "method": method,
           "sample_time": Ts, "repeats": repeats, "decimate": case.get("decimate", 1)}
    a = octave.ask(req)
    if not a.get("ok"):
      out["tools"]["Octave " + method] = {"error": a.get("error")}
      continue
    r = score(a["A"], a["B"], a["C"], a["D"], eu, ey, vu, vy)
    r["time_s"] = a["time_s"]
    r["note"] = a.get("note", "")
    if method == "n4sid" and case["format"] == "dat":
      # The same poles and output map with the B, D (and x0) that minimize the estimation record's
      # simulation error: separates what n4sid's (A, C) give from what its B, D formula adds.
      B2, D2 = pc.least_squares_bd(a["A"], a["C"], eu, ey, fit_d=True)
      r["ls_bd"] = score(a["A"], B2, a["C"], D2, eu, ey, vu, vy)
    out["tools"]["Octave " + method] = r
  print("  %-14s n=%d  %s" % (case["name"], case["order"], "  ".join(
      "%s %s" % (t, ("%.1f" % v["val_fit"][0]) if v and "val_fit" in v else
                 ("n/a" if v is None else ("same" if v.get("same_as_above") else "failed")))
      for t, v in out["tools"].items())), flush=True)
  return out


def ident_section(vsds, octave, shared, work, repeats, notes):
  ident_dir = os.path.join(work, "ident")
  os.makedirs(ident_dir, exist_ok=True)
  have_identify = vsds.built
  cases = []
  for ds in prepare_daisy(shared, ident_dir):
    for order in ds["orders"]:
      cases.append({
          "name": ds["name"], "label": "%s (%d/%d)" % (ds["name"], ds["split"], ds["rows"] - ds["split"]),
          "order": order, "s": ds["s"], "est": ds["est"], "val": ds["val"], "format": "dat",
          "oct_in": ds["inputs"], "oct_out": ds["outputs"], "sample_time": 1.0,
          "est_u": ds["est_data"][:, [i - 1 for i in ds["inputs"]]],
          "est_y": ds["est_data"][:, [i - 1 for i in ds["outputs"]]],
          "val_u": ds["val_data"][:, [i - 1 for i in ds["inputs"]]],
          "val_y": ds["val_data"][:, [i - 1 for i in ds["outputs"]]],
          "vsds_args": sum([["--input", str(i)] for i in ds["inputs"]], []) +
                       sum([["--output", str(i)] for i in ds["outputs"]], []) +
                       ["--sample-time", "1", "--time-domain", "discrete", "--block-rows", str(ds["s"]),
                        "--detrend", "none", "--fit-d"] + ds.get("vsds_args", []),
      })
  # Two chirp logs of the simulated rig (vsds chirp, noise seeds 1 and 2): the first to estimate on, the
  # second to validate on, each 200 000 samples covering the whole sweep (splitting one log sweep in
  # halves would validate on a band the estimation never saw). A labelled stand-in when chirp is absent.
  raw = {"est": os.path.join(ident_dir, "chirp_plunge_seed1.csv"), "val": os.path.join(ident_dir, "chirp_plunge_seed2.csv")}
  chirp_cmd = ("vsds chirp --rig sim --dof plunge --duration %g --rate-hz %g --seed 1 (estimation) and "
               "--seed 2 (validation)" % (CHIRP_SAMPLES / CHIRP_RATE_HZ, CHIRP_RATE_HZ))
  for seed, part in ((1, "est"), (2, "val")):
    rc, so, se, _ = vsds.run(["chirp", "--rig", "sim", "--dof", "plunge", "--duration",
                              "%g" % (CHIRP_SAMPLES / CHIRP_RATE_HZ), "--rate-hz", "%g" % CHIRP_RATE_HZ,
                              "--seed", str(seed), "--out", raw[part]])
    if rc != 0:
      raise RuntimeError("vsds chirp failed: " + cli_error(se, rc))
  notes.append("Chirp logs: " + chirp_cmd + "; means of u and y removed before identification.")
  est = os.path.join(ident_dir, "chirp_est.csv")
  val = os.path.join(ident_dir, "chirp_val.csv")
  demean_csv_log(raw["est"], est, ["u", "y"])
  demean_csv_log(raw["val"], val, ["u", "y"])
  names, de = read_csv_log(est)
  _, dv = read_csv_log(val)
  ti, ui, yi = names.index("t"), names.index("u"), names.index("y")
  Ts = float(np.median(np.diff(de[:, ti])))
  cases.append({
      "name": "chirp_plunge", "label": "chirp plunge, %d + %d samples (est log / val log)" % (len(de), len(dv)),
      "order": CHIRP_ORDER, "s": CHIRP_BLOCK_ROWS, "est": est, "val": val, "format": "csv",
      "oct_in": ["u"], "oct_out": ["y"], "sample_time": Ts,
      "est_u": de[:, [ui]], "est_y": de[:, [yi]], "val_u": dv[:, [ui]], "val_y": dv[:, [yi]],
      # the product's default otherwise (continuous-time model, columns t,u,y), with D fitted like
      # n4sid's: the same model class for both tools, as on the DaISy rows
      "vsds_args": ["--detrend", "none", "--block-rows", str(CHIRP_BLOCK_ROWS), "--fit-d"],
  })
  # At 10 kHz a 2nd-order subspace fit sees a nearly rank-deficient input Hankel matrix (SLICOT warns);
  # a user of Octave would decimate, so Octave is also given every 10th sample (model converted back to
  # the log's rate by d2c/c2d, scored on the same validation data). vsds always gets the full log.
  cases.append(dict(cases[-1], label=cases[-1]["label"] + ", Octave on every 10th sample", decimate=10,
                    reuse_vsds=True))
  results = [ident_case(vsds, octave, have_identify, c, repeats if c["format"] == "dat" else max(1, repeats // 2))
             for c in cases]
  return results, have_identify


def render_ident(results, have_identify):
  def fit_cell(v):
    if v is None:
      return NOT_AVAILABLE
    if v.get("same_as_above"):
      return "(as above)"
    if "error" in v:
      return "failed: " + str(v["error"])[:70].replace("|", "/")
    f = lambda xs: "/".join("%.1f" % x for x in xs)
    return "%s (est %s)%s%s" % (f(v["val_fit"]), f(v["est_fit"]), "" if v["stable"] else " unstable",
                                " ²" if v.get("note") else "")
  rows = []
  for r in results:
    c, t = r["case"], r["tools"]
    v, o, m = t.get("vsds"), t.get("Octave n4sid"), t.get("Octave moesp")
    if v and v.get("same_as_above"):
      v = next(x["tools"]["vsds"] for x in results if x["case"]["name"] == c["name"] and "decimate" not in x["case"])
    tv = v.get("time_s") if v and "error" not in v else None
    to = o.get("time_s") if o and "error" not in o else None
    tm = m.get("time_s") if m and "error" not in m else None
    dfit = "—"
    if v and "val_fit" in v and o and "val_fit" in o:
      dfit = "/".join("—" if np.isnan(a - b) else "%+.1f" % (a - b) for a, b in zip(v["val_fit"], o["val_fit"]))
    lsbd = fit_cell(o["ls_bd"]) if o and "ls_bd" in o else "—"
    unc = "%.1f" % (100 * r["uncovered"])
    if v and "uncovered" in v:
      unc += " / %.1f" % (100 * v["uncovered"])
    rows.append([c["label"], c["order"], fit_cell(v), fit_cell(o), lsbd, fit_cell(m), dfit, unc,
                 NOT_AVAILABLE if v is None else fmt_t(tv),
                 fmt_t(to), fmt_t(tm), ratio(to, tv)])
  return (md_table(["data (est/val samples)", "order", "vsds val fit % (est)", "Octave n4sid val fit % (est)",
                    "n4sid (A, C) + least-squares B, D val fit % (est)",
                    "Octave moesp val fit % (est)", "vsds − n4sid (val)",
                    "val input power where est input < 1 % of peak, % (run_peers / vsds)",
                    "vsds time", "n4sid time", "moesp time", "n4sid÷vsds time"], rows) +
          "\n\nExtrapolation check: the share of the validation input's power (Welch, Hann, 50 % overlap, one "
          "segment length for both parts) in frequency bins where the estimation input's power is below 1 % "
          "of its peak, computed here with scipy.signal.welch and, independently, by `vsds identify` (its "
          "model file's `identification.validation[].input_coverage`; it warns above 10 %). Where it is "
          "large the validation fit measures extrapolation: the estimation cost hardly weighs the response "
          "there. The \"n4sid (A, C) + least-squares B, D\" column keeps Octave's poles and output map and "
          "replaces its B, D by the ones that minimize the estimation part's simulation error (x0 fitted "
          "jointly, run_peers.py `least_squares_bd`): it shows how much of n4sid's validation fit comes "
          "from its poles and how much from its B, D formula, which does not minimize that error." +
          "\n\nFit % = 100·(1 − ‖y − ŷ‖/‖y − ȳ‖) of the *simulated* output on each part, initial state fitted "
          "by least squares on that part, computed by run_peers.py for every model alike (a continuous "
          "vsds model is discretized by ZOH at the log's sample time first); MIMO rows list one fit per "
          "output. DaISy data: column means removed over the whole record, sample time 1, discrete models, "
          "block rows s as in the benchmarks README (vsds: `--block-rows s --detrend none --fit-d`, so both tools "
          "fit exactly the file they are given and the same model class: Octave's n4sid estimates the "
          "feedthrough D, so vsds fits D too on these rows and on the chirp rows (its default for drive models is D = 0); vsds "
          "then refines the best of several subspace starts by output error; the ballbeam_innovations rows "
          "fit the same data with `--noise-model innovations`, vsds's prediction-error fit, scored alike). MIMO rows (CD_player_arm) "
          "pass both inputs and both outputs to every tool (`--input 1 --input 2 --output 3 --output 4`). Times: Octave = median of in-process runs of "
          "(read the file + n4sid/moesp); vsds = median of in-process runs of (read both logs + "
          "identify::Identify, which includes the multi-start, the refinement, the covariance and the "
          "validation) in vsds_peers_timer with the CLI's options, checked to give the CLI's validation "
          "fit (without the timer: `vsds identify` wall time minus the process start-up). A time ratio above 1 means vsds is faster. \"unstable\": the model has an eigenvalue "
          "outside the unit circle (its simulation fit then means little). ² control 3.4's `moesp` stops in "
          "SLICOT IB01BD (workspace, \"parameter number 30 is invalid\") at this (order, s); it was rerun with "
          "the package's default s.")


# ----------------------------------------------------------------------------------------------------
# Runtime step: the per-period control law (MESO + reference + two UIE-LQG DOF controllers + limits)
# ----------------------------------------------------------------------------------------------------
STEP_RATE_HZ = 10000.0
# system.md sections 2/4: case-1 virtual laws and the source's MESO parameters.
CASE1_LAWS = {"plunge": {"stiffness_poly": [50.0, 0.0, 300.0], "damping": 14.0, "sign": -1.0},
              "pitch": {"stiffness_poly": [0.3, 0.0, 30.0], "damping": 0.042, "sign": 1.0}}
MESO = {"p1": 90.0, "p2": 20000.0, "p3": 80000.0}
DEFAULT_LIMITS = {"voltage_max_v": 10.0, "slew_v_per_s": 1e5}


MESO_TABLE_INTERVALS = 64  # observer/meso.h kTransitionTableIntervals


def meso_table(meso, rate_hz):
  """Φ(n) = expm(A(n) T) and γ(n) = ∫₀ᵀ expm(A(n) σ) dσ · [-1, 0, 0]ᵀ for n = 0, 1/64, ..., 1, with
  A(n) = [[-p1,1,0],[-p2 n,0,1],[-p3 n,0,0]]: observer/meso.h's exact discretization with a
  first-order hold of the measurement (one augmented expm per node, as vsds computes it)."""
  import scipy.linalg
  phi, gamma = [], []
  for i in range(MESO_TABLE_INTERVALS + 1):
    n = i / MESO_TABLE_INTERVALS
    M = np.zeros((4, 4))
    M[:3, :3] = np.array([[-meso["p1"], 1, 0], [-meso["p2"] * n, 0, 1], [-meso["p3"] * n, 0, 0]]) / rate_hz
    M[0, 3] = -1.0 / rate_hz
    E = scipy.linalg.expm(M)
    phi.append(E[:3, :3].tolist())
    gamma.append(E[:3, 3].tolist())
  return {"phi": phi, "gamma": gamma}


def law_from_controller_config(path):
  """The discrete gain sets of a vsds.controller/1 file, in the law format both peers read."""
  with open(path) as f:
    cfg = json.load(f)
  law = {"rate_hz": float(cfg["rate_hz"]), "meso": dict(MESO), "dofs": {},
         "source": "the discrete gain sets of `vsds synthesize --design data/designs/default.json`"}
  meso = cfg.get("meso", {})
  for k in ("p1", "p2", "p3"):
    if k in meso:
      law["meso"][k] = float(meso[k])
  for dof in ("plunge", "pitch"):
    d = cfg["dofs"][dof]
    g = d["discrete"]
    gf = g.get("Gf", {})
    lim = d.get("limits", {})
    vl = d.get("virtual", d.get("law", {})) or {}
    law["dofs"][dof] = {
        "Ad": g.get("A", d.get("plant", {}).get("A")), "Bd": g.get("B"), "C": g.get("C"),
        "Kx": g["Kx"], "Kw": np.ravel(g["Kw"])[0], "Kr": np.ravel(g["Kr"])[0], "L": g["L"],
        "Kd": np.ravel(g["Kd"])[0], "Afd": np.ravel(gf.get("A", g.get("Af")))[0],
        "Bfd": np.ravel(gf.get("B", g.get("Bf")))[0], "Cf": np.ravel(gf.get("C", g.get("Cf")))[0],
        "stiffness_poly": vl.get("stiffness_poly", CASE1_LAWS[dof]["stiffness_poly"]),
        "damping": vl.get("damping", CASE1_LAWS[dof]["damping"]), "sign": CASE1_LAWS[dof]["sign"],
        "voltage_max_v": lim.get("voltage_max_v", DEFAULT_LIMITS["voltage_max_v"]),
        "slew_v_per_s": lim.get("slew_v_per_s", DEFAULT_LIMITS["slew_v_per_s"])}
  return law


def step_section(vsds, octave, scipy_peer, models, work, quick, notes):
  cfg_path = os.path.join(work, "controller.json")
  design = os.path.join(REPO, "data", "designs", "default.json")
  rc, so, se, _ = vsds.run(["synthesize", "--design", design, "--out", cfg_path])
  if rc != 0:
    raise RuntimeError("vsds synthesize --design %s failed: %s" % (design, cli_error(se, rc)))
  law = law_from_controller_config(cfg_path)
  table = meso_table(law["meso"], law["rate_hz"])
  law["meso_phi"], law["meso_gamma"] = table["phi"], table["gamma"]
  # observer/meso.cc kLinearRegionSquaredError: below it the step uses the exact n = 1 node.
  law["meso_linear_region_squared_error"] = 1e-6
  law_path = os.path.join(work, "control_law.json")
  write_json(law_path, law)
  notes.append("Runtime step gains: " + law["source"] + ".")
  res = {"law": law["source"]}
  res["vsds"] = None
  if vsds.timer and os.path.exists(cfg_path):
    try:
      res["vsds"] = vsds.timer_request({"op": "step", "law": law_path, "config": cfg_path, "steps": 200000})
    except RuntimeError as e:
      if "unsupported op" in str(e):
        notes.append("runtime step: vsds_peers_timer was built without the observer/control stages")
      else:
        res["vsds"] = {"error": str(e)}
  # Same law? Every implementation runs the same 2000 periods once; the final voltages must agree.
  check = {"Octave": octave.ask({"op": "step", "law": law_path, "steps": 2000, "repeats": 1}),
           "NumPy": scipy_peer.ask({"op": "step", "law": law_path, "steps": 2000, "repeats": 1})}
  if vsds.timer and os.path.exists(cfg_path):
    try:
      check["vsds"] = vsds.timer_request({"op": "step", "law": law_path, "config": cfg_path, "steps": 2000,
                                          "repeats": 1})
    except RuntimeError as e:
      if "unsupported op" not in str(e):
        notes.append("vsds_peers_timer step check failed: %s" % e)
  res["checksums"] = {k: v.get("checksum") for k, v in check.items() if v.get("ok", True)}
  # The runtime engineer's own Google Benchmark of the loop, when built: its step figures are quoted as
  # extra vsds rows (they may include more than the control law, e.g. the simulated rig or the logger).
  res["runtime_bench"] = []
  rb = os.path.join(os.path.dirname(vsds.timer or vsds.binary), "..", "bench", "runtime_bench")
  if os.path.exists(rb):
    p = subprocess.run([rb, "--benchmark_format=json", "--benchmark_min_time=0.2", "--benchmark_filter=ControlStep|LoopPeriod"],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
    try:
      for b in json.loads(p.stdout).get("benchmarks", []):
        unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "ns")]
        res["runtime_bench"].append((b["name"], b["real_time"] * unit))
    except (ValueError, KeyError):
      notes.append("runtime_bench output not understood; its rows are left out")
  steps_oct = 2000 if quick else 10000
  steps_np = 5000 if quick else 20000
  res["Octave"] = octave.ask({"op": "step", "law": law_path, "steps": steps_oct, "repeats": 3 if quick else 5})
  res["NumPy"] = scipy_peer.ask({"op": "step", "law": law_path, "steps": steps_np, "repeats": 3 if quick else 5})
  return res


def render_step(res):
  period = 1.0 / STEP_RATE_HZ
  rows = []
  tv = None
  v = res["vsds"]
  if v is not None and "error" not in v:
    tv = v["time_per_step_s"]
  for tool in ("vsds", "Octave", "NumPy"):
    a = res[tool]
    if a is None:
      rows.append([tool, NOT_AVAILABLE, "—", "—", "—"])
    elif "error" in a or not a.get("ok", True):
      rows.append([tool, "failed: " + str(a.get("error"))[:80], "—", "—", "—"])
    else:
      t = a["time_per_step_s"]
      rows.append([tool + ("" if tool == "vsds" else " (%d steps × %d)" % (a["steps"], a["repeats"])),
                   "%.3g µs" % (t * 1e6), "%.1f %%" % (100 * t / period),
                   "yes" if t < period else "NO", "1" if tool == "vsds" else ratio(t, tv)])
  for name, t in res.get("runtime_bench", []):
    rows.append(["vsds runtime_bench `%s`" % name, "%.3g µs" % (t * 1e6), "%.1f %%" % (100 * t / period),
                 "yes" if t < period else "NO", ratio(t, tv)])
  return (md_table(["implementation", "time per period", "share of the 100 µs period at 10 kHz",
                    "fits in the period", "÷ vsds"], rows) +
          "\n\nOne period = 2-DOF MESO update, the virtual spring-damper references, two UIE-LQG DOF "
          "controller steps (estimator, integrator, UIE filter) and the slew/voltage limits; the same "
          "equations and gains in each implementation (%s). Median over repeated runs of the loop inside "
          "one process, divided by the number of periods; no I/O. The vsds row is "
          "observer::DiscreteMeso + control::DofController ×2 compiled (vsds_peers_timer); the peers run "
          "the same exact MESO step (first-order hold of the measurement, n held at its midpoint value, the same 65-entry Φ/γ tables) and the same gain sets." % res["law"]
          + checksum_text(res.get("checksums", {})))


def checksum_text(sums):
  """States whether the implementations computed the same voltages (u_plunge + u_pitch after 2000
  periods of the same inputs)."""
  if not sums:
    return ""
  ref_name = "vsds" if "vsds" in sums else next(iter(sums))
  ref = sums[ref_name]
  parts = ["%s %.15g" % (k, v) for k, v in sums.items()]
  worst = max(abs(v - ref) / max(abs(ref), 1e-300) for v in sums.values())
  return ("\n\nSame law check: after the same 2000 periods, u_plunge + u_pitch = " + ", ".join(parts) +
          " (largest relative difference to %s: %.1e)." % (ref_name, worst))


# ----------------------------------------------------------------------------------------------------
# Summary ("How vsds compares")
# ----------------------------------------------------------------------------------------------------
def summarize(ric, gains, ident, step):
  rows = []
  # Riccati accuracy
  solved = [r for r in ric if r["tools"]["vsds"] and "rel_error" in r["tools"]["vsds"]]
  if not any(r["tools"]["vsds"] is not None for r in ric):
    rows.append(["Riccati accuracy (CAREX/DAREX closed forms)", NOT_AVAILABLE, "", ""])
  else:
    refused = [r["example"]["id"] for r in ric if r["tools"]["vsds"] and "error" in r["tools"]["vsds"]]
    as_good = [r for r in solved if "rel_error" in (r["tools"]["Octave"] or {}) and
               max(r["tools"]["vsds"]["rel_error"], pc.UNIT_ROUNDOFF) <=
               max(r["tools"]["Octave"]["rel_error"], pc.UNIT_ROUNDOFF)]
    worst = lambda tool, rs: max((r["tools"][tool]["rel_error"] for r in rs
                                  if r["tools"][tool] and "rel_error" in r["tools"][tool]), default=None)
    rows.append(["Riccati accuracy, %d CAREX/DAREX examples with closed forms" % len(ric),
                 "solved %d/%d; error ≤ Octave's on %d of them; worst error %s%s" % (
                     len(solved), len(ric), len(as_good), fmt_e(worst("vsds", solved)),
                     ("; refused " + ", ".join(refused)) if refused else ""),
                 "worst error on the same %d: %s" % (len(solved), fmt_e(worst("Octave", solved))),
                 "worst error on the same %d: %s" % (len(solved), fmt_e(worst("SciPy", solved)))])
  # Riccati time
  for eq in ("CARE", "DARE"):
    cells = {"vsds": [], "Octave": [], "SciPy": []}
    for r in ric:
      ex = r["example"]
      if (ex["family"], ex["n"]) not in TIMING_EXAMPLES or ("DARE" if ex["discrete"] else "CARE") != eq:
        continue
      for tool in cells:
        v = r["tools"][tool]
        cells[tool].append("n=%d %s" % (ex["n"], fmt_t(v.get("time_s")) if v and "error" not in v else
                                        (NOT_AVAILABLE if v is None else "refused")))
    rows.append(["%s solve time (n = 2 / 8 / 64)" % eq] + ["; ".join(cells[t]) for t in ("vsds", "Octave", "SciPy")])
  # gains
  if not gains or gains[0]["K_vsds"] is None and gains[0]["vsds_error"] is None:
    rows.append(["LQI / Kalman / UIE gains of both drive models vs Octave lqr/lqe", NOT_AVAILABLE, "", ""])
  else:
    d = [pc.relative_difference(g["K_vsds"], g["K_octave"]) if g["K_vsds"] is not None and g["K_octave"] is not None
         else float("nan") for g in gains]
    ds = [pc.relative_difference(g["K_scipy"], g["K_octave"]) if g["K_scipy"] is not None and g["K_octave"] is not None
          else float("nan") for g in gains]
    ok = all(x <= GAIN_AGREEMENT_TOLERANCE for x in d)
    rows.append(["LQI / Kalman / UIE gains of both drive models (%d gains)" % len(gains),
                 "largest relative difference to Octave %s (%s 1e-9)" % (fmt_e(max(d)), "within" if ok else "NOT within"),
                 "reference", "largest relative difference to Octave %s" % fmt_e(max(ds))])
  # identification
  def below_reason(r):
    """What the report knows about a row where vsds validates below n4sid."""
    reasons = []
    if r["uncovered"] >= 0.10:
      reasons.append("%.0f %% of that validation input's power is where the estimation input is < 1 %% of its "
                     "peak: extrapolation" % (100 * r["uncovered"]))
    v, o = r["tools"]["vsds"], r["tools"]["Octave n4sid"]
    if min(a - b for a, b in zip(v["est_fit"], o["est_fit"])) >= 0:
      reasons.append("vsds fits the estimation part better, %s %% against %s %%" % (
          "/".join("%.1f" % x for x in v["est_fit"]), "/".join("%.1f" % x for x in o["est_fit"])))
    if not o.get("stable", True):
      reasons.append("an open-loop unstable plant in closed loop: both models unstable" if not v.get("stable", True)
                     else "n4sid's model is unstable, vsds's stable")
    return "; ".join(reasons) or "no data property explains it"
  have = [r for r in ident if r["tools"].get("vsds") and "val_fit" in r["tools"]["vsds"]
          and not r["case"].get("reuse_vsds")]
  if not any(r["tools"].get("vsds") is not None for r in ident):
    rows.append(["Identification validation fit and time", NOT_AVAILABLE, "", ""])
  else:
    better = [r for r in have if "val_fit" in r["tools"]["Octave n4sid"] and
              min(a - b for a, b in zip(r["tools"]["vsds"]["val_fit"], r["tools"]["Octave n4sid"]["val_fit"])) >= 0]
    ratios = [r["tools"]["Octave n4sid"]["time_s"] / r["tools"]["vsds"]["time_s"] for r in have
              if r["tools"]["vsds"].get("time_s") and "time_s" in r["tools"]["Octave n4sid"]]
    rows.append(["Identification (%d dataset/order rows): validation fit vs Octave n4sid at the same order" %
                 len([r for r in ident if not r["case"].get("reuse_vsds")]),
                 "ran on %d; fit ≥ n4sid's on %d%s; time n4sid÷vsds median %s" % (
                     len(have), len(better), "".join(
                         "; below it on %s n=%d by %.1f (%s)" % (
                             r["case"]["name"], r["case"]["order"],
                             r["tools"]["Octave n4sid"]["val_fit"][0] - r["tools"]["vsds"]["val_fit"][0],
                             below_reason(r))
                         for r in have if r not in better and "val_fit" in r["tools"]["Octave n4sid"]),
                     "%.2g" % statistics.median(ratios) if ratios else "—") + mimo_summary(have),
                 "n4sid and moesp rows in the table below", "no subspace identification in SciPy"])
  # step
  v = step.get("vsds")
  cell = lambda a: ("%.3g µs" % (a["time_per_step_s"] * 1e6)) if a and a.get("ok", True) and "time_per_step_s" in a else (
      NOT_AVAILABLE if a is None else "failed")
  rows.append(["Runtime step (MESO + 2 UIE-LQG DOFs + limits), per 100 µs period at 10 kHz", cell(v),
               cell(step.get("Octave")), cell(step.get("NumPy")) + " (NumPy)"])
  return md_table(["row", "vsds", "Octave (control 3.4, SLICOT)", "SciPy"], rows)


# ----------------------------------------------------------------------------------------------------
# Machine, versions, report
# ----------------------------------------------------------------------------------------------------
def machine_info():
  info = {}
  try:
    out = subprocess.run(["lscpu"], stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
      k, _, v = line.partition(":")
      info[k.strip()] = v.strip()
  except OSError:
    pass
  blas = ""
  try:
    q = subprocess.run(["update-alternatives", "--query", "libblas.so.3-x86_64-linux-gnu"],
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True).stdout
    for line in q.splitlines():
      if line.startswith("Value:"):
        blas = line.split(":", 1)[1].strip()
  except OSError:
    pass
  return {"cpu": info.get("Model name", platform.processor()), "cores": info.get("CPU(s)", str(os.cpu_count())),
          "kernel": platform.release(), "blas": blas, "load": "%.2f %.2f %.2f" % os.getloadavg()}


def vsds_version(vsds):
  if not os.path.exists(vsds.binary):
    return "not built"
  rc, out, err, _ = vsds.run(["--version"])
  git = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE,
                       stderr=subprocess.DEVNULL, text=True).stdout.strip()
  return "%s (git %s)" % (out.strip() or err.strip(), git or "?")


def write_report(path, sections, machine, versions, notes, started, elapsed_s, command):
  lines = ["# vsds side by side with Octave (control, SLICOT) and SciPy", "",
           "Generated by `%s` on %s UTC in %.0f s. Do not edit by hand: regenerate." % (
               command, started.strftime("%Y-%m-%d %H:%M"), elapsed_s), "",
           "## Machine and tools", "",
           "- CPU: %s, %s cores (shared machine; load average at start %s); Linux %s" % (
               machine["cpu"], machine["cores"], machine["load"], machine["kernel"]),
           "- vsds: %s, Release build" % versions["vsds"],
           "- Octave %s, control %s (care/dare/lqr/lqe/n4sid/moesp call SLICOT), BLAS seen by Octave: %s" % (
               versions["octave"], versions["control"], versions["octave_blas"]),
           "- Python %s, NumPy %s, SciPy %s; system BLAS alternative: %s" % (
               versions["python"], versions["numpy"], versions["scipy"], machine["blas"] or "?"),
           "",
           "## How the numbers are taken", "",
           "- Every tool reads the same input files (Riccati problems as `vsds riccati` JSON, identification "
           "logs as .dat/.csv), written once per run under the build directory.",
           "- Octave and SciPy each run as one long-lived process for the whole report "
           "(`peers_octave_server.m`, `peers_scipy_server.py`, requests over a pipe): interpreter start-up, "
           "`pkg load control` and imports are paid once, before any timing, and never timed. Each figure is "
           "the median of repeated calls timed in-process around the call only.",
           "- vsds is timed in-process by `vsds_peers_timer` where that program exists, otherwise as the "
           "median wall time of repeated `vsds` CLI runs minus the median start-up of `vsds --version` "
           "measured just before; each row's timing column says which.",
           "- Rows run tool after tool back to back, so drift of the shared machine hits all tools alike.",
           "- Accuracy and fit are scored by this script for every tool alike, never taken from a tool's own "
           "report.", ""]
  if notes:
    lines += ["## Notes on this run", ""] + ["- " + n for n in notes] + [""]
  for title, body in sections:
    lines += ["## " + title, "", body, ""]
  text = "\n".join(lines)
  os.makedirs(os.path.dirname(path), exist_ok=True)
  with open(path + ".tmp", "w") as f:
    f.write(text)
  os.replace(path + ".tmp", path)


SUMMARY_BEGIN = "<!-- peers-summary:begin (written by tests/bench/peers/run_peers.py) -->"
SUMMARY_END = "<!-- peers-summary:end -->"


def update_readme_tables(summary_md, report_rel, stamp):
  """Replaces the text between the summary markers in every README that has them (this folder's, and
  the top-level one once the lead folds the section in), so the README table is the report's."""
  block = "%s\n%s\n\nFrom `%s`, %s.\n%s" % (SUMMARY_BEGIN, summary_md, report_rel, stamp, SUMMARY_END)
  for path in (os.path.join(HERE, "README.md"), os.path.join(REPO, "README.md")):
    if not os.path.exists(path):
      continue
    with open(path) as f:
      text = f.read()
    if SUMMARY_BEGIN not in text or SUMMARY_END not in text:
      continue
    head, rest = text.split(SUMMARY_BEGIN, 1)
    _, tail = rest.split(SUMMARY_END, 1)
    with open(path + ".tmp", "w") as f:
      f.write(head + block + tail)
    os.replace(path + ".tmp", path)


def main():
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--build-dir", default=os.path.join(REPO, "build"), help="vsds build directory")
  ap.add_argument("--out", default=os.path.join(REPO, "reports", "benchmarks.md"), help="report to write")
  ap.add_argument("--shared", default=os.path.join(REPO, "..", "shared"), help="the ../shared reference folder")
  ap.add_argument("--quick", action="store_true", help="fewer repeats (for trying the script out)")
  ap.add_argument("--no-install", action="store_true", help="never apt-get; fail if a peer is missing")
  args = ap.parse_args()
  started = datetime.datetime.utcnow()
  t_start = time.perf_counter()
  ensure_peers(args.no_install)
  work = os.path.join(os.path.abspath(args.build_dir), "peers")
  os.makedirs(work, exist_ok=True)
  vsds = Vsds(os.path.join(args.build_dir, "bin", "vsds"), os.path.join(args.build_dir, "bench", "vsds_peers_timer"),
              work)
  notes = []
  if not os.path.exists(vsds.binary):
    notes.append("no vsds binary at %s: every vsds column is empty" % vsds.binary)
  octave = Peer("octave", ["octave", "--no-gui", "-q", "--no-window-system", "--norc",
                           os.path.join(HERE, "peers_octave_server.m")], os.path.join(work, "octave.log"))
  scipy_peer = Peer("scipy", ["/usr/bin/python3", os.path.join(HERE, "peers_scipy_server.py")],
                    os.path.join(work, "scipy.log"))
  try:
    ov = octave.ask({"op": "versions"})
    sv = scipy_peer.ask({"op": "versions"})
    versions = {"vsds": vsds_version(vsds), "octave": ov["octave"], "control": ov["control"],
                "octave_blas": ov["blas"], "python": sv["python"], "numpy": sv["numpy"], "scipy": sv["scipy"]}
    budget = 0.2 if args.quick else 0.5
    sections = []
    print("riccati:", flush=True)
    ric, have_ric = riccati_section(vsds, octave, scipy_peer, os.path.join(work, "riccati"), budget, notes)
    sections.append(("Riccati equations: CAREX / DAREX examples with closed-form solutions",
                     render_riccati(ric, have_ric).replace("~%s", "~%.1f s" % budget)))
    print("gains:", flush=True)
    models = drive_models(notes)
    gdir = os.path.join(work, "gains")
    os.makedirs(gdir, exist_ok=True)
    gains = gains_section(vsds, octave, scipy_peer, gain_problems(models, gdir), have_ric)
    sections.append(("LQR / LQE gains of the two drive models (vsds riccati vs Octave lqr/lqe)",
                     render_gains(gains, have_ric)))
    print("identification:", flush=True)
    ident, have_id = ident_section(vsds, octave, os.path.abspath(args.shared), work, 3 if args.quick else 5, notes)
    sections.append(("Identification: validation fit and wall time (vsds identify vs Octave n4sid / moesp)",
                     render_ident(ident, have_id)))
    print("runtime step:", flush=True)
    step = step_section(vsds, octave, scipy_peer, models, work, args.quick, notes)
    sections.append(("Runtime step cost vs the same control law in Octave and NumPy", render_step(step)))
    sections.insert(0, ("How vsds compares (summary of the tables below)", summarize(ric, gains, ident, step)))
  finally:
    octave.close()
    scipy_peer.close()
  cmd = "/usr/bin/python3 tests/bench/peers/run_peers.py" + (" --quick" if args.quick else "")
  machine = machine_info()
  write_report(args.out, sections, machine, versions, notes, started, time.perf_counter() - t_start, cmd)
  if os.path.abspath(args.out) == os.path.join(REPO, "reports", "benchmarks.md"):
    update_readme_tables(sections[0][1], "reports/benchmarks.md",
                         "%s UTC, %s (%s cores), vsds %s" % (started.strftime("%Y-%m-%d %H:%M"), machine["cpu"],
                                                              machine["cores"], versions["vsds"]))
  print("wrote", os.path.relpath(args.out, os.getcwd()))


if __name__ == "__main__":
  main()
