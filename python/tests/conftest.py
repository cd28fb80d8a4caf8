"""Fixtures of the Python interface's tests: the CLI they are compared with
(MRSUSP_CLI, set by ctest), a short simulated recording made by it, and the
F-16 ground-vibration data."""
import csv
import json
import os
import subprocess

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
F16_CSV = os.path.join(ROOT, "..", "shared", "data", "f16-gvt", "F16Data_FullMSine_Level1.csv")
F16_MAT = os.path.join(ROOT, "..", "shared", "data", "f16-gvt", "F16Data_FullMSine_Level1.mat")
# One short run of the identification experiment, as the CLI's tests use.
SIM = dict(protocol="hold", hold=12, settle=2, fs=2000, seed=3)


def sim_args(opts=SIM):
    args = []
    for k, v in opts.items():
        args += ["--" + k.replace("_", "-"), str(v)]
    return args


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("MRSUSP_CLI", os.path.join(ROOT, "build", "mrsusp"))
    assert os.path.exists(path), "the CLI to compare with: set MRSUSP_CLI"

    def run(*args, check=True):
        p = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode:
            raise AssertionError("mrsusp %s: %s" % (" ".join(map(str, args)), p.stderr))
        return p
    return run


@pytest.fixture(scope="session")
def sim_file(cli, tmp_path_factory):
    """SIM simulated by the CLI, as a MAT file (doubles exact)."""
    path = tmp_path_factory.mktemp("sim") / "rec.mat"
    cli("simulate", *sim_args(), "-o", path)
    return str(path)


def read_frf(path):
    """frf.csv: (metadata dict, {column: array})."""
    meta, rows = {}, []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                if "=" in line:
                    k, v = line[1:].split("=", 1)
                    meta[k.strip()] = v.strip()
            else:
                rows.append(line)
    r = list(csv.reader(rows))
    cols = {}
    for j, name in enumerate(r[0]):
        cols[name] = np.array([float(x[j]) if x[j] != "" else np.nan for x in r[1:]])
    return meta, cols


def read_json(path):
    with open(path) as f:
        return json.load(f)
