"""Shared set-up of the Python tests: the CLI next to the module (VSDS_BINARY, set by CTest), the
source tree and chirp logs written once per session by the CLI."""
import json
import os
import subprocess

import pytest

SOURCE = os.environ.get("VSDS_SOURCE_DIR",
                        os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
VSDS = os.environ.get("VSDS_BINARY", os.path.join(SOURCE, "build", "bin", "vsds"))


def cli(*args, check=True):
    """Runs the CLI; returns the CompletedProcess (stdout, stderr, returncode)."""
    r = subprocess.run([VSDS] + [str(a) for a in args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError("vsds %s failed (%d): %s" % (" ".join(map(str, args)), r.returncode,
                                                          r.stderr))
    return r


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    """A scratch folder for the session (CTest puts pytest's base under build/tmp/python)."""
    return str(tmp_path_factory.mktemp("vsds"))


@pytest.fixture(scope="session")
def logs(work):
    """Short chirp logs of both DOFs (estimation and validation), written by the CLI."""
    out = {}
    for dof in ("plunge", "pitch"):
        for seed in (1, 2):
            path = os.path.join(work, "%s_%d.csv" % (dof, seed))
            cli("chirp", "--rig", "sim", "--dof", dof, "--duration", "2", "--seed", seed,
                "--out", path)
            out[(dof, seed)] = path
    return out


@pytest.fixture(scope="session")
def design(work, logs):
    """The demo's design (data/designs/tuned.json) on models the CLI identified from `logs`."""
    for dof in ("plunge", "pitch"):
        cli("identify", "--log", logs[(dof, 1)], "--order", "2", "--name", dof, "--out",
            os.path.join(work, dof + ".json"))
    with open(os.path.join(SOURCE, "data/designs/tuned.json")) as f:
        d = json.load(f)
    for dof in d["dofs"].values():
        dof["model"] = os.path.basename(dof["model"])
    path = os.path.join(work, "design.json")
    with open(path, "w") as f:
        json.dump(d, f)
    return path
