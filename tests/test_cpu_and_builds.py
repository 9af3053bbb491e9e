"""CPU code-path choice (heightnorm.cl.cpu); compiler output captured, never printed (kept in
Runtime.build_logs, shown with HEIGHTNORM_DEBUG=1, part of KernelBuildError); a CLI message."""

import os
import subprocess
import sys

import numpy as np

_COLD_BUILD = r"""
import numpy as np, heightnorm as hn
from heightnorm.cl.runtime import get_runtime
img = np.random.default_rng(0).integers(0, 255, (20, 40, 3), dtype=np.uint8)
hn.normal_map(img, filter="prewitt5")
logs = get_runtime().build_logs
assert logs and all(isinstance(v, str) for v in logs.values()), logs
print("built", len(logs))
"""


def _run(env_extra, tmp_path):
    env = dict(os.environ, HEIGHTNORM_CACHE_DIR="off", POCL_CACHE_DIR=str(tmp_path / "pocl"),
               PYTHONWARNINGS="default", **env_extra)
    env.pop("HEIGHTNORM_DEBUG", None)
    env.update(env_extra)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-c", _COLD_BUILD], capture_output=True, text=True,
                          env=env, timeout=600)


def test_a_cold_build_prints_nothing(tmp_path):
    # A fresh PoCL cache: the compiler really runs (and warns, on CPUs without AVX-512).
    result = _run({}, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.startswith("built")
    assert result.stderr == ""


def test_debug_shows_the_build_logs(tmp_path):
    result = _run({"HEIGHTNORM_DEBUG": "1"}, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "heightnorm: build log of kernels/maps/normals_vec.cl" in result.stderr


def test_a_failed_build_keeps_its_log(monkeypatch):
    import pytest

    import heightnorm as hn
    from heightnorm.cl import runtime

    rt = runtime.get_runtime()
    monkeypatch.setattr(runtime, "_kernel_source", lambda name: "__kernel void k(void) { x; }")
    with pytest.raises(hn.KernelBuildError) as info:
        rt.program("maps/does_not_exist", ("HN_TEST_BROKEN=1",))
    assert "undeclared identifier" in info.value.build_log
    assert "kernels/maps/does_not_exist.cl" in str(info.value)
    assert np.any([k.startswith("kernels/maps/does_not_exist.cl") for k in rt.build_logs])


def test_isa_and_paths_follow_the_cpu_flags(monkeypatch):
    from heightnorm.cl import cpu

    class Device:
        preferred_vector_width_float = 8

    def with_flags(flags):
        monkeypatch.setattr(cpu, "cpu_info", lambda: cpu.CpuInfo("test", frozenset(flags)))

    for flags, isa, paths in [
            ({"sse2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vbmi"}, "avx512-vbmi",
             ["avx512", "avx2", "generic"]),
            ({"sse2", "avx", "avx2", "fma", "avx512f", "avx512bw"}, "avx512",
             ["avx512", "avx2", "generic"]),
            ({"sse2", "avx", "avx2", "fma"}, "avx2", ["avx2", "generic"]),
            ({"sse2", "avx", "avx2"}, "avx", ["generic"]),
            ({"sse2"}, "sse", ["generic"])]:
        with_flags(flags)
        assert cpu.device_isa(Device()) == isa
        assert cpu.supported_paths(Device()) == paths
        assert cpu.kernel_path(Device(), "auto") == paths[0]
        assert cpu.kernel_path(Device(), "generic") == "generic"
    with_flags(())  # no /proc/cpuinfo: PoCL's preferred vector width decides
    assert cpu.device_isa(Device()) == "avx2"
    monkeypatch.setenv(cpu.PATH_ENV, "AVX2 ")
    assert cpu.kernel_path(Device()) == "avx2"


def test_output_with_a_folder_of_no_images_names_the_folder(tmp_path, capsys):
    from heightnorm.cli import main

    folder = tmp_path / "adir.png"
    folder.mkdir()
    try:
        code = main(["normal", str(folder), "-o", str(tmp_path / "n.png")])
    except SystemExit as exc:
        code = exc.code
    assert code != 0
    err = capsys.readouterr().err
    assert f"{folder}: folder has no image files" in err
    assert "exactly one INPUT" not in err
    assert not (tmp_path / "n.png").exists()
