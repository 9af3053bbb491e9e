"""Device choice on machines this one is not: a GPU beside PoCL, no GPU, no OpenCL at all.

pyopencl's ``get_platforms`` is replaced by fakes, so the order of choice (an explicit spec,
then the first GPU, then PoCL, then any device), the spec grammar and the ``*`` of
``heightnorm devices`` are checked without the hardware. The fakes carry only the attributes
device choice and listing read; nothing here builds a program.
"""

import numpy as np
import pyopencl as cl
import pytest

import heightnorm as hn
from heightnorm.cl import runtime
from heightnorm.cli import main


class FakePlatform:
    def __init__(self, name, devices):
        self.name = name
        self.version = "OpenCL 3.0 fake"
        self._devices = devices
        for device in devices:
            device.platform = self

    def get_devices(self):
        return list(self._devices)


class FakeDevice:
    def __init__(self, name, kind):
        self.name = name
        self.type = kind
        self.version = "OpenCL 3.0"
        self.max_compute_units = 4
        self.global_mem_size = 1 << 30
        self.platform = None

    def __repr__(self):
        return f"<FakeDevice {self.name}>"


CPU, GPU, ACCELERATOR = cl.device_type.CPU, cl.device_type.GPU, cl.device_type.ACCELERATOR


def _pocl():
    return FakePlatform("Portable Computing Language", [FakeDevice("cpu-znver3", CPU)])


@pytest.fixture
def platforms(monkeypatch):
    """``platforms(*fakes)`` makes pyopencl report exactly those platforms; the environment's
    device choices (conftest sets HEIGHTNORM_DEVICE=pocl) are cleared."""
    monkeypatch.delenv("HEIGHTNORM_DEVICE", raising=False)
    monkeypatch.delenv("PYOPENCL_CTX", raising=False)

    def install(*fakes):
        monkeypatch.setattr(cl, "get_platforms", lambda: list(fakes))
        return fakes
    return install


def test_gpu_is_chosen_before_pocl(platforms):
    pocl, nvidia = platforms(_pocl(), FakePlatform("NVIDIA CUDA", [
        FakeDevice("NVIDIA GeForce RTX 4070", GPU)]))
    assert runtime.resolve_device() is nvidia.get_devices()[0]
    assert runtime.resolve_device("gpu") is nvidia.get_devices()[0]
    assert runtime.resolve_device("cpu") is pocl.get_devices()[0]
    assert runtime.resolve_device("pocl") is pocl.get_devices()[0]


def test_pocl_is_chosen_before_other_cpus(platforms):
    intel, pocl = platforms(FakePlatform("Intel(R) OpenCL", [FakeDevice("Xeon", CPU)]),
                            _pocl())
    assert runtime.resolve_device() is pocl.get_devices()[0]
    assert runtime.resolve_device("cpu") is intel.get_devices()[0]  # "cpu": the first CPU


def test_any_device_when_no_gpu_or_pocl(platforms):
    (fpga,) = platforms(FakePlatform("Vendor FPGA", [FakeDevice("Board", ACCELERATOR)]))
    assert runtime.resolve_device() is fpga.get_devices()[0]


def test_spec_grammar(platforms):
    pocl, nvidia = platforms(_pocl(), FakePlatform("NVIDIA CUDA", [
        FakeDevice("NVIDIA GeForce RTX 4070", GPU), FakeDevice("NVIDIA RTX A2000", GPU)]))
    a, b = nvidia.get_devices()
    assert runtime.resolve_device("1:1") is b
    assert runtime.resolve_device("1") is a  # a platform index alone: its first device
    assert runtime.resolve_device("0:0") is pocl.get_devices()[0]
    # a case-insensitive part of "<platform> <device>", first match wins
    assert runtime.resolve_device("geforce") is a
    assert runtime.resolve_device("A2000") is b
    assert runtime.resolve_device("cuda") is a
    assert runtime.resolve_device(" Portable ") is pocl.get_devices()[0]
    for spec, words in (("radeon", "matches no OpenCL device"), ("1:5", "platform 1 and index 5"),
                        ("accelerator", "no ACCELERATOR device")):
        with pytest.raises(ValueError, match=words):
            runtime.resolve_device(spec)


def test_environment_names_the_device(platforms, monkeypatch):
    pocl, nvidia = platforms(_pocl(), FakePlatform("NVIDIA CUDA", [
        FakeDevice("NVIDIA GeForce RTX 4070", GPU)]))
    monkeypatch.setenv("HEIGHTNORM_DEVICE", "pocl")
    assert runtime.resolve_device() is pocl.get_devices()[0]
    assert runtime.resolve_device("gpu") is nvidia.get_devices()[0]  # the argument wins


def test_devices_command_marks_the_default(platforms, capsys):
    platforms(_pocl(), FakePlatform("NVIDIA CUDA", [FakeDevice("NVIDIA GeForce RTX 4070", GPU)]))
    assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    marked = [line for line in lines if line.startswith("*")]
    assert len(marked) == 1 and "[1:0] GPU  NVIDIA GeForce RTX 4070 (NVIDIA CUDA" in marked[0]
    assert lines[0].startswith("  [0:0] CPU  cpu-znver3 (Portable Computing Language")


def test_devices_command_marks_pocl_without_gpu(platforms, capsys):
    platforms(FakePlatform("Intel(R) OpenCL", [FakeDevice("Xeon", CPU)]), _pocl())
    assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line[0] for line in lines] == [" ", "*"]


def test_gpu_without_a_gpu_is_one_line(platforms, sample, tmp_path, capsys):
    platforms(_pocl())
    out = tmp_path / "n.png"
    assert main(["normal", str(sample), "-o", str(out), "--device", "gpu"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("heightnorm: error: ") and err.count("\n") == 1
    assert err.endswith("device 'gpu': no GPU device found (see 'heightnorm devices')\n")
    assert not out.exists()
    with pytest.raises(ValueError, match="no GPU device"):
        hn.normal_map(np.zeros((4, 4), np.float32), device="gpu")


@pytest.mark.parametrize("broken", ["raises", "empty", "no devices"])
@pytest.mark.parametrize("argv", [["devices"], ["normal", "{sample}", "-o", "{tmp}/n.png"],
                                  ["preview", "{tmp}/m.png", "-o", "{tmp}/p.png"]])
def test_no_opencl_is_one_line_through_main(monkeypatch, sample, tmp_path, capsys, broken,
                                            argv):
    monkeypatch.delenv("HEIGHTNORM_DEVICE", raising=False)
    monkeypatch.delenv("PYOPENCL_CTX", raising=False)

    def get_platforms():
        if broken == "raises":
            raise cl.LogicError("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")
        return [] if broken == "empty" else [FakePlatform("Empty", [])]
    hn.write_image(tmp_path / "m.png", np.full((8, 8, 3), 128, np.uint8))
    monkeypatch.setattr(cl, "get_platforms", get_platforms)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([a.format(sample=sample, tmp=tmp_path) for a in argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith("heightnorm: error: no OpenCL platform found; install the PoCL CPU "
                          "driver with 'pip install \"pyopencl[pocl]\"'")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    with pytest.raises(hn.OpenCLUnavailableError):
        hn.list_devices()
