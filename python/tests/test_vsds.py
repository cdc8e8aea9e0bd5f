"""The Python module against the CLI on the same inputs (identical models, gains and numbers to the
last bit: both run the same library code, so any difference is a defect of the binding), its
exceptions, its arrays and the GIL."""
import json
import os
import re
import threading
import time

import numpy as np
import pytest

import vsds
from conftest import SOURCE, cli

SCENARIO = os.path.join(SOURCE, "data/scenarios/case1.json")


def load(path):
    with open(path) as f:
        return json.load(f)


def test_identify_equals_cli_to_the_bit(work, logs):
    flags = dict(validate=logs[("plunge", 2)], order=2, input_delay="auto", name="plunge",
                 detrend="linear")
    out = os.path.join(work, "cli_model.json")
    cli("identify", "--log", logs[("plunge", 1)], "--validate", logs[("plunge", 2)], "--order", 2,
        "--input-delay", "auto", "--name", "plunge", "--detrend", "linear", "--out", out)
    model, report = vsds.identify(logs[("plunge", 1)], **flags)
    want = load(out)
    for key in ("A", "B", "C", "D", "input_delay_s", "fit", "name", "time_domain"):
        assert model.json[key] == want[key], key
    # The arrays are the model's matrices (Eigen storage handed over, column-major).
    for key in "ABCD":
        assert np.array_equal(getattr(model, key), np.array(want[key])), key
        assert not getattr(model, key).flags["OWNDATA"]
    assert "validation" in report.brief and report.data["poles"]
    assert report.data["validation"][0]["fit_percent"] == want["identification"]["validation"][0][
        "fit_percent"]


def test_identify_out_writes_the_cli_file(work, logs):
    path = os.path.join(work, "py_model.json")
    model, _ = vsds.identify(logs[("pitch", 1)], order=2, name="pitch", out=path)
    assert load(path)["A"] == model.json["A"]


def test_identify_from_arrays_equals_from_the_file(logs):
    """A log given as NumPy arrays identifies to the model of the same log given as its file."""
    raw = vsds.load_log(logs[("plunge", 1)], detrend="none")
    from_file, _ = vsds.identify(logs[("plunge", 1)], order=2, name="plunge")
    from_arrays, _ = vsds.identify({"u": raw["u"], "y": raw["y"],
                                    "sample_time_s": raw["sample_time_s"]}, order=2, name="plunge")
    for key in ("A", "B", "C", "D"):
        assert from_arrays.json[key] == from_file.json[key], key
    with pytest.raises(vsds.InputError, match="key 'sample_time_s' missing"):
        vsds.identify({"u": raw["u"], "y": raw["y"]})


def test_load_log_arrays(logs):
    log = vsds.load_log(logs[("plunge", 1)])
    assert log["u"].dtype == np.float64 and log["u"].shape == (20001,)
    assert not log["u"].flags["OWNDATA"]  # the loader's vector, not a copy
    assert log["sample_time_s"] == pytest.approx(1e-4, rel=1e-12)
    assert log["metadata"]["dof"] == "plunge"
    # Mean detrend (the default): the mean of what is returned is zero to rounding.
    assert abs(log["u"].mean()) < 1e-12


def test_synthesize_file_and_dict_equal_cli(work, design):
    out = os.path.join(work, "cli_controller.json")
    cli("synthesize", "--design", design, "--out", out)
    want = load(out)
    from_file = vsds.synthesize(design)
    from_dict = vsds.synthesize(load(design), base_dir=work)
    for c in (from_file, from_dict):
        for dof in ("plunge", "pitch"):
            for domain in ("continuous", "discrete"):
                assert c.json["dofs"][dof][domain] == want["dofs"][dof][domain], (dof, domain)
            assert np.array_equal(c.gains(dof)["Kx"], np.array(want["dofs"][dof]["discrete"]["Kx"]))
    assert from_file.content_hash == want["content_hash"]


def test_riccati_equals_cli(work):
    for name, discrete in (("carex_1_1.json", False), ("darex_1_1.json", True)):
        path = os.path.join(SOURCE, "data/riccati", name)
        r = cli("riccati", "--problem", path, *(["--discrete"] if discrete else []))
        want = json.loads(r.stdout)
        p = load(path)
        args = {k: np.array(p[k], dtype=float) for k in ("A", "B", "Q", "R", "S", "G") if k in p}
        got = (vsds.dare if discrete else vsds.care)(**args)
        assert got["json"]["X"] == want["X"], name
        assert np.array_equal(got["X"], np.array(want["X"])), name
        # Independent check: the residual of the defining equation at the returned X.
        A, Q = args["A"], args["Q"]
        X = got["X"]
        if "B" in args and not discrete:
            B, R = args["B"], args["R"]
            res = A.T @ X + X @ A - X @ B @ np.linalg.solve(R, B.T @ X) + Q
            # Relative to the terms' size: a backward-stable solver leaves ~1e-15 of it.
            assert np.linalg.norm(res) <= 1e-10 * (1 + np.linalg.norm(Q) + 2 * np.linalg.norm(A @ X))


def test_flutter_equals_cli():
    want = json.loads(cli("flutter", "--scenario", SCENARIO, "--json").stdout)
    got = vsds.flutter(SCENARIO)
    for key in ("flutter_speed_mps", "flutter_frequency_hz", "divergence_speed_mps"):
        assert got[key] == want[key], key


def test_run_equals_cli(work, design):
    config = os.path.join(work, "run_controller.json")
    cli("synthesize", "--design", design, "--out", config)
    csv = os.path.join(work, "cli_run.csv")
    summary_path = os.path.join(work, "cli_run.json")
    cli("run", "--config", config, "--scenario", SCENARIO, "--duration", "0.5", "--log", csv,
        "--summary", summary_path)
    want = load(summary_path)
    summary, log = vsds.run(config, SCENARIO, duration_s=0.5)
    for key in ("tracking_rms", "tracking_nrmse_percent", "periods", "final_state", "flutter"):
        assert summary[key] == want[key], key
    with open(csv) as f:
        lines = [l for l in f if not l.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    for i, n in enumerate(names):
        if n in ("step_ns", "wake_latency_ns"):  # measured wall-clock times
            continue
        assert np.array_equal(log[n], data[:, i], equal_nan=True), n
    ideal, ideal_log = vsds.run(config, SCENARIO, rig="ideal", duration_s=0.5)
    assert ideal["rig"] == "ideal" and ideal_log["t"].size > 0


def test_meso_tune_equals_cli(work):
    out = os.path.join(work, "cli_meso.json")
    # A small budget (~160 evaluations: about the fewest that meet the velocity-gain bound); this
    # checks that both paths give the same tuning, not the tuning's quality.
    budget = ["--global-evaluations", "120", "--local-evaluations", "40", "--seed", "3",
              "--max-gain-error-percent", "0.5"]
    cli("meso", "tune", *budget, "--out", out)
    meso, report = vsds.meso_tune(global_evaluations=120, local_evaluations=40, seed=3,
                                  max_gain_error_percent=0.5)
    want = load(out)
    assert (meso["p1"], meso["p2"], meso["p3"]) == (want["p1"], want["p2"], want["p3"])
    assert "p1" in report


def cli_error(*args):
    r = cli(*args, check=False)
    m = re.match(r"vsds: error: (.*)\n", r.stderr)
    assert m, r.stderr
    return r.returncode, m.group(1)


def test_input_error_has_the_cli_message(work):
    missing = os.path.join(work, "missing.csv")
    status, message = cli_error("identify", "--log", missing, "--out", os.path.join(work, "x.json"))
    assert status == 2
    with pytest.raises(vsds.InputError) as e:
        vsds.identify(missing)
    assert str(e.value) == message
    assert isinstance(e.value, vsds.Error) and not isinstance(e.value, vsds.ComputationError)
    with pytest.raises(vsds.InputError, match="--order: expected an integer 1..8 or 'auto'"):
        vsds.identify(missing, order=9)


def test_computation_error_has_the_cli_message(work):
    path = os.path.join(work, "unstabilizable.json")
    with open(path, "w") as f:
        json.dump({"A": [[1.0]], "B": [[0.0]], "Q": [[1.0]], "R": [[1.0]]}, f)
    status, message = cli_error("riccati", "--problem", path)
    assert status == 1
    with pytest.raises(vsds.ComputationError) as e:
        vsds.care(A=[[1.0]], B=[[0.0]], Q=[[1.0]], R=[[1.0]])
    assert str(e.value) == message
    assert isinstance(e.value, vsds.Error)


def ticks_during(call):
    """How often a second Python thread ticked (about every millisecond) while `call` ran, and
    how long the call took."""
    done = threading.Event()
    ticks = []

    def ticker():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.02)  # the ticker is running
    start = time.perf_counter()
    try:
        call()
    finally:
        end = time.perf_counter()
        done.set()
        t.join()
    return len([x for x in ticks if start <= x <= end]), end - start


def test_identify_releases_the_gil(work):
    """A second Python thread keeps running during a long identify (200 000 samples)."""
    log = os.path.join(work, "long.csv")
    cli("chirp", "--rig", "sim", "--dof", "plunge", "--out", log)  # 20 s at 10 kHz
    # The detector first, on a call that holds the GIL (the regex engine's backtracking never
    # releases it): the ticker cannot run inside it, a tick or two at its edges at most.
    # Longer inputs until the call lasts a tenth of a second (the work grows ~1.6x per character).
    for length in range(28, 45):
        held, held_s = ticks_during(lambda: re.match(r"(a|aa)+$", "a" * length + "b"))
        if held_s > 0.1:
            break
    assert held_s > 0.1 and held < 10, (held, held_s)
    # Released: it ticks about every millisecond of a call of about a second; ten ticks is
    # progress on however loaded a machine, without making this a timing test.
    n, seconds = ticks_during(lambda: vsds.identify(log, order=2))
    assert seconds > 0.2, "identify too short to tell"
    assert n >= 10, "the second thread ticked %d times during a %.3f s identify" % (n, seconds)


def readme_example():
    """The Python example of the README (between its markers), as written."""
    with open(os.path.join(SOURCE, "README.md")) as f:
        text = f.read()
    m = re.search(r"<!-- python-example -->\n```python\n(.*?)```", text, re.S)
    assert m, "README.md has no <!-- python-example --> block"
    return m.group(1)


def test_readme_example_runs_as_written(tmp_path):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 10
    # The README's own commands before it: the two chirp logs, from the checkout (data/ there).
    os.symlink(os.path.join(SOURCE, "data"), tmp_path / "data")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for dof in ("plunge", "pitch"):
            cli("chirp", "--rig", "sim", "--dof", dof, "--out", dof + ".csv")
            cli("chirp", "--rig", "sim", "--dof", dof, "--seed", "2", "--out", dof + "_val.csv")
        exec(compile(code, "README.md", "exec"), {})
        c = load("controller.json")
        assert c["format"] == "vsds.controller/1"
        cli("run", "--config", "controller.json", "--scenario", SCENARIO, "--duration", "0.1")
    finally:
        os.chdir(cwd)
