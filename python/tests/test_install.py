"""`cmake --install` puts the package where the Python it was built for finds it."""
import os
import pathlib
import subprocess
import sys

import pytest

from conftest import BUILD


def test_the_installed_package_imports_and_fits(tmp_path):
    cache = (BUILD / "CMakeCache.txt").read_text()
    install_dir = next(line.split("=", 1)[1] for line in cache.splitlines()
                       if line.startswith("PHONGFIT_PYTHON_INSTALL_DIR:"))
    subprocess.run(["cmake", "--install", str(BUILD), "--prefix", str(tmp_path)], check=True,
                   capture_output=True)
    site = tmp_path / install_dir
    assert (site / "phongfit" / "__init__.py").exists()
    code = ("import phongfit, sys; print(phongfit.__file__); "
            "s = {'lights': [{'position': [0, 0, 1, 0]}], 'geometry': {'sphere': {'radius': 1}}}; "
            "m = {'kd': [0.5, 0.5, 0.5], 'ks': [0, 0, 0]}; "
            "r = phongfit.fit(s, phongfit.synth(s, m, 500)); print(r['kd'][0])")
    env = dict(os.environ, PYTHONPATH=str(site))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    file, kd = done.stdout.split()
    assert pathlib.Path(file).is_relative_to(site)
    assert abs(float(kd) - 0.5) < 1e-9
