"""vsds from Python: identification, synthesis, MESO tuning, flutter, runs and Riccati solvers on
NumPy arrays, through the same library calls as the `vsds` CLI (README "Python").

Build: the README's commands build the package into build/python/vsds/; use it with
PYTHONPATH=build/python. Errors are vsds.InputError (the CLI's exit status 2) and
vsds.ComputationError (exit status 1), both vsds.Error, with the CLI's messages.
"""
import json as _json
import os as _os
import tempfile as _tempfile

import numpy as _np

from . import _vsds
from ._vsds import ComputationError, Error, InputError

__all__ = ["Error", "InputError", "ComputationError", "Model", "Report", "Controller", "load_log",
           "identify", "synthesize", "meso_tune", "flutter", "run", "care", "dare"]


class Report:
    """What `vsds identify` prints (brief, or full with --verbose) and the model file's
    "identification" block as a dict (fit, residual tests, poles, ...)."""

    def __init__(self, brief, full, data):
        self.brief = brief
        self.full = full
        self.data = data

    def __str__(self):
        return self.brief


class Model:
    """A vsds.model/1 model: A, B, C, D as NumPy arrays, the file's other keys in .json."""

    def __init__(self, arrays, document):
        self.A, self.B, self.C, self.D = (arrays[k] for k in "ABCD")
        self.json = document
        self.name = document["name"]
        self.time_domain = document["time_domain"]
        self.sample_time_s = document.get("sample_time_s", 0.0)
        self.input_delay_s = document.get("input_delay_s", 0.0)

    def save(self, path):
        """Writes the model file (the JSON `vsds identify --out` writes); returns `path`."""
        with open(path, "w") as f:
            _json.dump(self.json, f, indent=2)
        return path


class Controller:
    """A vsds.controller/1 config: .json is the document, .gains(dof, "discrete") its gains."""

    def __init__(self, document, report):
        self.json = document
        self.content_hash = document.get("content_hash", "")
        self.report = report

    def gains(self, dof, domain="discrete"):
        """{name: NumPy array} of one DOF's gains (Kx, Kw, Kr, L, Kd, ...)."""
        block = self.json["dofs"][dof][domain]
        return {k: _np.asarray(v, dtype=float) for k, v in block.items()
                if isinstance(v, (list, int, float)) and not isinstance(v, bool)}

    def save(self, path):
        """Writes the config (the hashed document `vsds synthesize --out` writes: the hash is of
        the values, which JSON carries exactly); returns `path`."""
        with open(path, "w") as f:
            _json.dump(self.json, f, indent=2)
        return path


def _flags(options):
    """Keyword options as CLI flags: order=2 -> --order 2, fit_d=True -> --fit-d, a list repeats
    the flag (log=[a, b] -> --log a --log b); False and None are left out."""
    flags = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            flags.append(flag)
            continue
        for v in value if isinstance(value, (list, tuple)) else [value]:
            flags += [flag, repr(v) if isinstance(v, float) else str(v)]
    return flags


def load_log(path, input="u", output="y", time="t", sample_time_s=0.0, detrend="mean",
             decimate=1):
    """A log as `vsds identify` reads it (CSV, headerless text, MAT): a dict with the
    preprocessed signals "u" and "y" (NumPy arrays), "sample_time_s", "metadata", ..."""
    return _vsds.load_log(path, input, output, time, sample_time_s, detrend, decimate)


def _split_logs(logs):
    """File paths and logs given as arrays ({"u", "y", "sample_time_s"} dicts)."""
    if logs is None:
        return [], []
    if isinstance(logs, (str, _os.PathLike, dict)):
        logs = [logs]
    paths = [_os.fspath(x) for x in logs if not isinstance(x, dict)]
    arrays = [x for x in logs if isinstance(x, dict)]
    return paths, arrays


def identify(log, **options):
    """`vsds identify --log LOG [options]`: the CLI's options as keywords (order=2 or "auto",
    input_delay=0.0 or "auto", validate=PATH or [PATHS], name=..., fit_d=True, out=PATH, ...),
    parsed by the CLI's own parser. A log (estimation or validation) may also be given as arrays:
    {"u": ..., "y": ..., "sample_time_s": ...} (NumPy float64 vectors; load_log's result works).
    Returns (Model, Report); out=PATH also writes the model file."""
    paths, arrays = _split_logs(log)
    vpaths, varrays = _split_logs(options.pop("validate", None))
    options = dict(options, log=paths, validate=vpaths)
    r = _vsds.identify(_flags(options), arrays, varrays)
    model = Model(r, r["model"])
    return model, Report(r["brief_report"], r["full_report"], r["model"]["identification"])


def _absolute_paths(design, base):
    """A design dict with its relative model and MESO file paths made absolute against `base`
    (a design file resolves them against its own folder)."""
    design = _json.loads(_json.dumps(design))
    for dof in design.get("dofs", {}).values():
        if isinstance(dof, dict) and isinstance(dof.get("model"), str):
            dof["model"] = _os.path.join(base, dof["model"])
    meso = design.get("meso")
    if isinstance(meso, dict) and isinstance(meso.get("file"), str):
        meso["file"] = _os.path.join(base, meso["file"])
    return design


def synthesize(design, rate_hz=None, discretization=None, out=None, base_dir=None):
    """`vsds synthesize --design DESIGN`: `design` is a vsds.design/1 file path or a dict of
    one (its relative model paths relative to `base_dir`, default the working directory).
    Returns a Controller; out=PATH also writes the config."""
    args = (rate_hz or 0.0, discretization or "", out or "")
    if isinstance(design, (str, _os.PathLike)):
        r = _vsds.synthesize(_os.fspath(design), *args)
    else:
        base = _os.path.abspath(base_dir or _os.getcwd())
        with _tempfile.TemporaryDirectory(prefix="vsds_design_") as tmp:
            path = _os.path.join(tmp, "design.json")
            with open(path, "w") as f:
                _json.dump(_absolute_paths(design, base), f)
            r = _vsds.synthesize(path, *args)
    return Controller(r["config"], r["full_report"])


def meso_tune(out=None, **options):
    """`vsds meso tune`: options seed, max_phase_lag_deg, max_gain_error_percent,
    max_standstill_noise_counts_per_s,
    min_decay_rate_rad_s, no_worse_than_reference, global_evaluations, local_evaluations,
    global_algorithm ("crs2"/"direct"), rate_hz, counts_per_rev. Returns the vsds.meso/1 dict
    (p1, p2, p3, rate_hz, metrics) and the report text."""
    r = _vsds.meso_tune(options, out or "")
    return r["meso"], r["full_report"]


def flutter(scenario, speed_min_mps=None, speed_max_mps=None, sweep_points=None):
    """`vsds flutter --scenario S --json`: the flutter and divergence boundaries as a dict."""
    return _vsds.flutter(_os.fspath(scenario), speed_min_mps or 0.0, speed_max_mps or 0.0,
                         sweep_points or 0)


def _read_csv_log(path):
    """{column: NumPy array} and the metadata of a run log CSV. It holds shortest round-trip
    decimals, so the arrays are the logged doubles exactly."""
    metadata, lines = {}, []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                key, sep, value = line[1:].strip().partition(":")
                if sep:
                    metadata[key.strip()] = value.strip()
            else:
                lines.append(line)
    names = lines[0].strip().split(",")
    data = _np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {n: _np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}, metadata


def run(config, scenario, rig="sim", controller="uie-lqg", duration_s=10.0, seed=1, log=None,
        summary=None):
    """`vsds run` in lock-step on the simulated rig ("sim") or the ideal springs ("ideal").
    Returns (summary dict, log): the log is {column: NumPy array} of the run log's columns plus
    "metadata". log=PATH.csv keeps the CSV, summary=PATH writes the summary JSON."""
    if log is not None and not _os.fspath(log).lower().endswith(".csv"):
        raise InputError("run: log: expected a .csv path (the log is returned as arrays), got '%s'"
                         % _os.fspath(log))
    with _tempfile.TemporaryDirectory(prefix="vsds_run_") as tmp:
        path = _os.fspath(log) if log is not None else _os.path.join(tmp, "run.csv")
        r = _vsds.run(_os.fspath(config), _os.fspath(scenario), rig, controller,
                      float(duration_s), int(seed), path, _os.fspath(summary or ""))
        columns, metadata = _read_csv_log(path)
    columns["metadata"] = metadata
    return r["summary"], columns


def _riccati(discrete, A, B=None, Q=None, R=None, S=None, G=None):
    def m(x):
        return _np.zeros((0, 0)) if x is None else _np.atleast_2d(_np.asarray(x, dtype=float))
    r = _vsds.riccati(discrete, m(A), m(B), m(Q), m(R), m(S), m(G))
    return r


def care(A, B=None, Q=None, R=None, S=None, G=None):
    """Continuous algebraic Riccati equation (`vsds riccati`): A'X + XA - (XB + S)R^-1(B'X + S')
    + Q = 0, or with G = B R^-1 B' given. Returns a dict: X, K, closed_loop_poles (NumPy),
    residual_norm, relative_residual, condition_estimate, message, json (the CLI's output)."""
    return _riccati(False, A, B, Q, R, S, G)


def dare(A, B=None, Q=None, R=None, S=None, G=None):
    """Discrete algebraic Riccati equation (`vsds riccati --discrete`); as care()."""
    return _riccati(True, A, B, Q, R, S, G)
