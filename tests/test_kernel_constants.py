"""Kernel constants: Python owns them (heightnorm/cl/constants.py), the kernels only require them.

A kernel that defined one of them itself could drift from the host's value unnoticed; one built
without them, or with a value its code is not written for, must fail to build.
"""

import re

import pytest

from heightnorm.cl import constants, runtime
from heightnorm.cl.runtime import Runtime, _kernel_source, get_runtime, kernel_folder
from heightnorm.errors import KernelBuildError

PROGRAMS = sorted(p.relative_to(kernel_folder()).with_suffix("").as_posix()
                  for p in kernel_folder().glob("*/*.cl"))


def test_every_program_is_listed():
    assert set(constants.PROGRAM_CONSTANTS) <= set(PROGRAMS)
    assert {"maps/normals_vec", "maps/filters", "preview/preview"} <= set(PROGRAMS)


@pytest.mark.parametrize("program", PROGRAMS)
def test_kernels_do_not_define_the_hosts_constants(program):
    source = _kernel_source(program)  # common.h inlined
    for name in constants.program_constants(program):
        assert not re.search(rf"^\s*#\s*define\s+{name}\b", source, re.MULTILINE), \
            f"kernels/{program}.cl defines {name}; it is passed by heightnorm/cl/constants.py"


@pytest.mark.parametrize("program", PROGRAMS)
def test_kernels_require_their_constants(program):
    source = _kernel_source(program)
    required = dict(constants.PROGRAM_CONSTANTS.get(program, {}))
    if "HEIGHTNORM_COMMON_H" in source:  # common.h inlined: its edge codes
        required.update(constants.program_constants(program))
    for name in required:
        assert re.search(rf"!defined\({name}\)", source), \
            f"kernels/{program}.cl does not require {name} (#if !defined({name}) / #error)"


def test_program_defines_reach_the_build(monkeypatch):
    seen = []
    build = runtime._build

    def spy(context, source, options):
        seen.append(options)
        return build(context, source, options)

    monkeypatch.setattr(runtime, "_build", spy)
    rt = Runtime(get_runtime().device)  # a fresh program cache
    rt.program("maps/filters")
    assert seen and "-DLANES=8" in seen[0] and "-DEDGE_MIRROR=2" in seen[0]


def test_scene_layout_is_contiguous_and_matches_the_array():
    offsets = constants.scene_offsets()
    assert offsets["SC_OBJECT"] == 0 and offsets["SC_COUNT"] == sum(
        constants.SCENE_LAYOUT.values())
    from heightnorm.preview import scene
    assert scene._SC == offsets


@pytest.mark.parametrize("program, name, value", [
    ("maps/filters", "LANES", 4),
    ("maps/normals_vec", "ITEM_ROWS", 4),
    ("preview/preview", "PV_LANES", 16),
])
def test_a_value_the_kernel_is_not_written_for_fails_to_build(monkeypatch, program, name, value):
    table = {k: dict(v) for k, v in constants.PROGRAM_CONSTANTS.items()}
    table[program][name] = value
    monkeypatch.setattr(constants, "PROGRAM_CONSTANTS", table)
    rt = Runtime(get_runtime().device)
    with pytest.raises(KernelBuildError, match=name):
        rt.program(program, ("HN_FILTER=sobel3", "HN_OUTPUT=u8")
                   if program == "maps/normals_vec" else ())


def test_a_missing_constant_fails_to_build(monkeypatch):
    table = {k: dict(v) for k, v in constants.PROGRAM_CONSTANTS.items()}
    del table["maps/filters"]["LANES"]
    monkeypatch.setattr(constants, "PROGRAM_CONSTANTS", table)
    rt = Runtime(get_runtime().device)
    with pytest.raises(KernelBuildError, match="LANES"):
        rt.program("maps/filters")
