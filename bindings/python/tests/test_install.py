"""`cmake --install build --prefix P` installs the Python package: it imports from P alone and
runs (docs/embedding.md, "Python")."""

import glob
import os
import subprocess
import sys

import pytest


def test_installed_package_imports_and_runs(tmp_path):
    build = os.environ.get("AF_BINARY_DIR")
    cmake = os.environ.get("AF_CMAKE", "cmake")
    if not build:
        pytest.fail("AF_BINARY_DIR is not set; run through ctest")
    prefix = tmp_path / "prefix"
    r = subprocess.run([cmake, "--install", build, "--prefix", str(prefix), "--component",
                        "python"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    inits = glob.glob(str(prefix / "**" / "angioforce" / "__init__.py"), recursive=True)
    assert len(inits) == 1, inits
    site = os.path.dirname(os.path.dirname(inits[0]))
    assert glob.glob(os.path.join(site, "angioforce", "_core*.so"))
    # a clean interpreter that sees only the installed tree (not build/python)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = site
    code = ("import angioforce, angioforce.env as e; print(angioforce.__file__); "
            "s = angioforce.Simulation('straight', {'instrument.n_nodes': 20}); s.step(1e-4, 0); "
            "print(s.n_steps, e.NavigationEnv(overrides={'instrument.n_nodes': 30}).reset(seed=0)[0].shape)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=str(tmp_path), timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split("\n")
    assert lines[0].startswith(str(prefix)), lines[0]
    assert lines[1] == "1 (15,)"
