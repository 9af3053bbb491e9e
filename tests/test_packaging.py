"""The OpenCL sources ship inside the wheel and are found from an installed package."""

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = os.path.join(os.path.dirname(__file__), "..")


def test_wheel_contains_kernels(tmp_path):
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                          str(tmp_path), ROOT], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    if run.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {run.stderr[-300:]}")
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
