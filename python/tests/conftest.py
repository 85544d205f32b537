"""Shared fixtures and helpers: the bundled example scene and material, the built program, the
comparison of a result with the command line's, and the check of an error's message."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import phongfit

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("PHONGFIT_BUILD_DIR", REPO / "build"))


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def binary():
    path = pathlib.Path(os.environ.get("PHONGFIT_BINARY", BUILD / "phongfit"))
    assert path.exists(), f"{path}: build phongfit_cli first"
    return path


@pytest.fixture()
def scene():
    """data/example/scene.json as a dict, without its samples CSV."""
    scene = json.loads((REPO / "data/example/scene.json").read_text())
    del scene["samples"]
    return scene


@pytest.fixture()
def material():
    material = json.loads((REPO / "data/example/material.json").read_text())
    del material["description"]
    return material


def write_csv(path, samples):
    """samples.csv from a dict of arrays, every double in 17 significant digits (exact)."""
    names = [n for n in ("light", "px", "py", "pz", "nx", "ny", "nz", "r", "g", "b", "vx", "vy",
                         "vz", "weight") if n in samples]
    table = np.column_stack([np.asarray(samples[n], dtype=np.float64) for n in names])
    fmt = ["%d" if n == "light" else "%.17g" for n in names]
    np.savetxt(path, table, fmt=fmt, delimiter=",", header=",".join(names), comments="")


def read_csv(path):
    """samples.csv as a dict of arrays (the shortest forms the program writes read back exactly)."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="ascii")
    return {name: np.asarray(data[name]) for name in data.dtype.names}


def run(binary, *args):
    """Runs the program; returns its exit code (stderr shown on failure)."""
    done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    assert done.returncode in (0, 1), done.stderr
    return done.returncode


def compare(module, cli, path=""):
    """Same keys everywhere, the same numbers bit for bit (but the seconds), the same strings
    wherever the library's words are not rewritten into the command line's flags."""
    assert type(module) is type(cli), (path, module, cli)
    if isinstance(module, dict):
        assert module.keys() == cli.keys(), path
        for key in module:
            compare(module[key], cli[key], f"{path}.{key}")
    elif isinstance(module, list):
        assert len(module) == len(cli), path
        for i, (a, b) in enumerate(zip(module, cli)):
            compare(a, b, f"{path}[{i}]")
    elif isinstance(module, float):
        if not path.endswith("seconds"):
            assert module.hex() == cli.hex(), (path, module, cli)
    elif isinstance(module, str):
        if "FitOptions::" not in module and "FitData::" not in module:
            assert module == cli, path
    else:
        assert module == cli, path


def expect_error(call, *words):
    """`call()` raises phongfit.InputError (a ValueError) whose message holds every one of
    `words`; returns the message."""
    with pytest.raises(ValueError) as raised:
        call()
    assert isinstance(raised.value, phongfit.InputError)
    message = str(raised.value)
    for word in words:
        assert word in message, (word, message)
    return message
