import os
import threading

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cl import runtime


def test_list_devices_and_specs():
    devices = hn.list_devices()
    assert devices and all(d.spec.count(":") == 1 for d in devices)
    for d in devices:
        assert runtime.resolve_device(d.spec).name.strip() == d.name
    assert runtime.resolve_device("cpu").type & 2


def test_bad_device_specs():
    with pytest.raises(ValueError, match="no-such-device"):
        runtime.resolve_device("no-such-device")
    with pytest.raises(ValueError, match="99:0"):
        runtime.resolve_device("99:0")
    with pytest.raises(TypeError):
        runtime.resolve_device(3.5)


def test_env_and_explicit_choice(monkeypatch):
    spec = hn.list_devices()[0].spec
    monkeypatch.setenv("HEIGHTNORM_DEVICE", spec)
    assert runtime.resolve_device().int_ptr == runtime.resolve_device(spec).int_ptr
    monkeypatch.delenv("HEIGHTNORM_DEVICE")
    monkeypatch.setenv("PYOPENCL_CTX", "0")  # pyopencl's grammar: platform 0, its first device
    import pyopencl as cl
    chosen = runtime.resolve_device()
    first = cl.get_platforms()[0].get_devices()[0]
    assert chosen.int_ptr == first.int_ptr


def test_programs_cached_and_kernels_per_thread():
    rt = runtime.get_runtime()
    assert rt is runtime.get_runtime()
    assert rt.program("maps/normals") is rt.program("maps/normals")
    k = rt.kernel("maps/normals", "normals_sobel3_u8_interior")
    assert k is rt.kernel("maps/normals", "normals_sobel3_u8_interior")
    other = []
    t = threading.Thread(target=lambda: other.append(rt.kernel("maps/normals",
                                                               "normals_sobel3_u8_interior")))
    t.start()
    t.join()
    assert other[0] is not k


def test_build_error_carries_log(monkeypatch, tmp_path):
    (tmp_path / "common.h").write_text("")
    (tmp_path / "broken.cl").write_text("__kernel void f(__global float *x) { x[0] = y; }")
    monkeypatch.setattr(runtime, "kernel_folder", lambda: tmp_path)
    rt = runtime.Runtime(runtime.resolve_device())
    with pytest.raises(hn.KernelBuildError) as info:
        rt.program("broken")
    assert "broken.cl" in str(info.value) and "y" in info.value.build_log


def test_no_platform_message(monkeypatch):
    import pyopencl as cl

    def none():
        raise cl.LogicError("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")
    monkeypatch.setattr(cl, "get_platforms", none)
    with pytest.raises(hn.OpenCLUnavailableError, match="pocl"):
        hn.list_devices()


def test_threads_give_serial_results():
    rng = np.random.default_rng(3)
    images = [rng.random((64 + i, 48), dtype=np.float32) for i in range(8)]
    serial = [hn.normal_map(im) for im in images]
    results = [None] * 8

    def work(i):
        for _ in range(3):
            results[i] = hn.normal_map(images[i])
    threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(results, serial, strict=True):
        np.testing.assert_array_equal(a, b)


def test_no_opencl_at_import():
    import subprocess
    import sys
    code = ("import heightnorm, heightnorm.cl.runtime as r; "
            "assert not r._runtimes; print('ok')")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.stdout.strip() == "ok", run.stderr


#: Run in a fresh process: build one program through the binary cache and print how each
#: cl.Program was made, "source" (compiled) or "binary" (loaded from the cache's file). The
#: process that built a program from source stores its binary (at the latest when it exits).
_CACHE_PROBE = """
import sys, pyopencl as cl, heightnorm.cl.runtime as r
made = []
class Spy:
    def __getattr__(self, name):
        return getattr(cl, name)
    def Program(self, context, *args):
        made.append("source" if isinstance(args[0], str) else "binary")
        return cl.Program(context, *args)
r.cl = Spy()
rt = r.get_runtime()
k = rt.kernel("maps/normals_vec", "normals_central_u8_u8_x16",
              ("HN_FILTER=central", "HN_OUTPUT=u8", "HN_SOURCE_u8"))
assert k.function_name == "normals_central_u8_u8_x16"
print(r.binary_cache_dir(), ",".join(made))
"""


@pytest.mark.parametrize("pocl_cache", [None, "0"])
def test_program_binaries_cached_between_processes(tmp_path, pocl_cache):
    import subprocess
    import sys
    env = dict(os.environ, HEIGHTNORM_CACHE_DIR=str(tmp_path / "cache"))
    if pocl_cache is not None:
        env["POCL_KERNEL_CACHE"] = pocl_cache

    def probe(mode):
        run = subprocess.run([sys.executable, "-c", _CACHE_PROBE, mode], capture_output=True,
                             text=True, env=env, timeout=300)
        assert run.returncode == 0, run.stderr
        folder, made = run.stdout.split()
        assert folder == str(tmp_path / "cache")
        return made
    assert probe("first") == "source"
    assert len(list((tmp_path / "cache").iterdir())) == 1
    # a second process loads the stored binary and compiles nothing
    assert probe("plain") == "binary"
    assert probe("plain") == "binary"


def test_pocl_defaults_leave_the_users_settings(monkeypatch):
    device = runtime.resolve_device()
    monkeypatch.delenv("POCL_WORK_GROUP_SPECIALIZATION", raising=False)
    runtime.Runtime(device)
    assert os.environ["POCL_WORK_GROUP_SPECIALIZATION"] == "0"
    monkeypatch.setenv("POCL_WORK_GROUP_SPECIALIZATION", "1")
    runtime.Runtime(device)
    assert os.environ["POCL_WORK_GROUP_SPECIALIZATION"] == "1"


_ONE_COMPILE_PROBE = """
import numpy as np, heightnorm as hn
rgb = np.zeros((40, 48, 3), np.uint8)
rgb[10:30, 12:36] = 200
hn.normal_map(rgb, filter="central")
"""


def test_first_run_compiles_each_kernel_once(tmp_path):
    """A first run (empty caches) compiles one work-group function per kernel: the generic one,
    which its launches use and which the stored program binary needs, not also one for the
    work-group size (POCL_DEFAULTS in heightnorm/cl/runtime.py)."""
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k != "POCL_WORK_GROUP_SPECIALIZATION"}
    env.update(HEIGHTNORM_CACHE_DIR=str(tmp_path / "cache"), POCL_CACHE_DIR=str(tmp_path / "pocl"))
    run = subprocess.run([sys.executable, "-c", _ONE_COMPILE_PROBE], capture_output=True,
                         text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr
    # PoCL's kernel cache: <program>/<kernel>/<work-group size>/<kernel>.so (none where the
    # device is not PoCL's)
    functions = sorted((tmp_path / "pocl").rglob("*.so"))
    if functions:
        assert {f.parent.name for f in functions} == {"0-0-0"}, functions
    assert len(list((tmp_path / "cache").iterdir())) == 1  # the program's binary


def test_binary_cache_dir_settings(monkeypatch):
    monkeypatch.delenv("PYOPENCL_NO_CACHE", raising=False)
    monkeypatch.setenv("HEIGHTNORM_CACHE_DIR", "off")
    assert runtime.binary_cache_dir() is None
    monkeypatch.setenv("HEIGHTNORM_CACHE_DIR", "/some/where")
    assert runtime.binary_cache_dir() == "/some/where"
    monkeypatch.delenv("HEIGHTNORM_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/xdg")
    assert runtime.binary_cache_dir() == os.path.join("/xdg", "heightnorm")
    monkeypatch.setenv("PYOPENCL_NO_CACHE", "1")
    assert runtime.binary_cache_dir() is None


def test_broken_binary_cache_falls_back(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    cache.write_text("not a folder")
    monkeypatch.setenv("HEIGHTNORM_CACHE_DIR", str(cache))
    rt = runtime.Runtime(runtime.resolve_device())
    kernel = rt.kernel("maps/normals_vec", "normals_sobel3_u8_f32_x16",
                       ("HN_FILTER=sobel3", "HN_OUTPUT=u8"))
    assert kernel.function_name == "normals_sobel3_u8_f32_x16"
    assert kernel.num_args > 0
    assert cache.read_text() == "not a folder"  # left as it was


def test_host_arrays_recycled_only_when_unreferenced():
    pool = runtime._HostPool()
    a = pool.empty((1024, 1024, 3), np.uint8)
    a[:] = 7
    address = a.ctypes.data
    view = a[10:20, ::2]
    del a
    b = pool.empty((1024, 1024, 3), np.uint8)  # the view still holds the first block
    assert b.ctypes.data != address
    b[:] = 1
    assert (view == 7).all()
    del view
    c = pool.empty((1024, 1024, 3), np.uint8)  # now it may come back
    assert c.ctypes.data == address
    assert c.flags.c_contiguous and c.flags.writeable and c.dtype == np.uint8
    small = pool.empty((4, 4), np.float32)
    assert small.base is None  # small arrays are plain numpy
    pool.clear()


def test_results_survive_later_calls():
    rng = np.random.default_rng(5)
    h1, h2 = (rng.random((600, 700), dtype=np.float32) for _ in range(2))
    first = hn.normal_map(h1)
    copy = first.copy()
    for _ in range(3):
        hn.normal_map(h2)
    np.testing.assert_array_equal(first, copy)
