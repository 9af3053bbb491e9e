"""The OpenCL sources ship inside the wheel and are found from an installed package."""

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = os.path.join(os.path.dirname(__file__), "..")

#: pip's words when the isolated build cannot fetch its backend (setuptools, wheel) or finds
#: none: the only failures that say nothing about heightnorm's packaging, so the only skips.
NO_BUILD_BACKEND = ("No matching distribution found", "Could not find a version that satisfies",
                    "NewConnectionError", "Temporary failure in name resolution",
                    "Network is unreachable", "Name or service not known", "ConnectTimeout",
                    "ReadTimeoutError", "BackendUnavailable", "No module named 'setuptools'")


def _skip_or_fail(run) -> None:
    text = run.stdout + run.stderr
    reason = next((words for words in NO_BUILD_BACKEND if words in text), None)
    if reason is not None:
        pytest.skip(f"no build backend here ({reason}): {run.stderr[-300:]}")
    pytest.fail(f"the wheel build failed:\n{text[-3000:]}")


def test_wheel_contains_kernels(tmp_path):
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                          str(tmp_path), ROOT], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    if run.returncode != 0:
        _skip_or_fail(run)
    wheel = next(p for p in os.listdir(tmp_path) if p.endswith(".whl"))
    names = set(zipfile.ZipFile(tmp_path / wheel).namelist())
    folder = pathlib.Path(ROOT, "kernels")
    kernels = {p.relative_to(folder).as_posix() for p in folder.rglob("*")
               if p.suffix in (".cl", ".h")}
    assert len(kernels) >= 6
    assert {f"heightnorm/kernels/{n}" for n in kernels} <= names
    assert "heightnorm/cli/__init__.py" in names


def test_kernel_folder_found():
    from heightnorm.cl.runtime import kernel_folder
    assert (kernel_folder() / "common.h").is_file()


def test_a_broken_build_fails_rather_than_skips():
    class Run:
        stdout = ""
        stderr = "error: invalid command 'bdist_wheel'"
    with pytest.raises(pytest.fail.Exception, match="bdist_wheel"):
        _skip_or_fail(Run())
    Run.stderr = "ERROR: No matching distribution found for setuptools>=68"
    with pytest.raises(pytest.skip.Exception, match="no build backend"):
        _skip_or_fail(Run())


def test_importing_the_package_and_cli_loads_no_heavy_optional_modules():
    """Every CLI run pays for what ``import heightnorm.cli`` loads: scipy (~0.3 s, used only by
    baking and MikkTSpace tangents), trimesh, scikit-image and dask are imported where used."""
    code = ("import sys, heightnorm, heightnorm.cli; "
            "print(sorted({m.split('.')[0] for m in sys.modules} "
            "& {'scipy', 'trimesh', 'skimage', 'dask', 'pygltflib'}))")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "[]"
