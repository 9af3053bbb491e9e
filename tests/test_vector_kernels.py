"""The CPU vector kernels (kernels/maps/normals_vec.cl) against the per-pixel kernels and
references.

Both layouts must give the same bits for every filter, edge mode, output and size, in particular
widths around the 16-pixel vector width, heights around the 8 rows a work-item computes, and
images smaller than a filter's footprint.
"""

import subprocess
import sys

import numpy as np
import pytest
import reference as ref

import heightnorm as hn
from heightnorm.cl import cpu
from heightnorm.cl.runtime import get_runtime
from heightnorm.maps import normals_launch as normals

FILTERS = list(hn.FILTERS)
EDGES = list(hn.EDGES)
# Every width up to one vector and a bit, one or five rows (fewer rows than a work-item's eight,
# fewer than a footprint), and some larger odd shapes.
SHAPES = [(h, w) for h in (1, 5) for w in range(1, 18)] + [
    (2, 2), (3, 1), (2, 16), (9, 31), (6, 32), (9, 33), (3, 47), (8, 50),
    # around the 8 rows of a work-item: partial last items, items wholly inside (radius 2)
    (7, 20), (12, 16), (17, 33), (24, 18), (26, 47)]


def _cpu_paths() -> list[str]:
    rt = get_runtime()
    return cpu.supported_paths(rt.device) if rt.cpu else ["auto"]


@pytest.fixture(autouse=True, params=_cpu_paths())
def cpu_path(request, monkeypatch):
    """Every test here runs once per CPU code path this CPU can execute (heightnorm.cl.cpu)."""
    monkeypatch.setenv(cpu.PATH_ENV, request.param)
    return request.param


@pytest.fixture
def layout(monkeypatch):
    """Call ``layout(name, fn, *args, **kwargs)`` with KERNEL_LAYOUT set to ``name``."""
    def run(name, fn, *args, **kwargs):
        monkeypatch.setattr(normals, "KERNEL_LAYOUT", name)
        try:
            return fn(*args, **kwargs)
        finally:
            monkeypatch.setattr(normals, "KERNEL_LAYOUT", "auto")
    return run


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("edge", EDGES)
def test_every_shape_matches_pixel_kernels_and_reference(rng, layout, filt, edge):
    for shape in SHAPES:
        h = rng.random(shape).astype(np.float32)
        got = layout("vector", hn.height_to_normal, h, strength=3.0, filter=filt, edge=edge)
        want = layout("pixel", hn.height_to_normal, h, strength=3.0, filter=filt, edge=edge)
        np.testing.assert_array_equal(got, want, err_msg=str(shape))
        np.testing.assert_allclose(got, ref.normals(h, strength=3.0, filt=filt, edge=edge),
                                   atol=2e-6, rtol=0, err_msg=str(shape))


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("bits", [8, 16, 32])
def test_packed_outputs_match_pixel_kernels(rng, layout, filt, bits):
    for shape in [(7, 3), (13, 16), (6, 17), (33, 45), (4, 70)]:
        h = (rng.random(shape) * 4 - 2).astype(np.float32)
        for edge in EDGES:
            kwargs = dict(bits=bits, strength=2.0, filter=filt, edge=edge, convention="directx")
            got = layout("vector", hn.normal_map, h, **kwargs)
            want = layout("pixel", hn.normal_map, h, **kwargs)
            np.testing.assert_array_equal(got, want, err_msg=f"{shape} {edge}")


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("filt", ["sobel3", "central", "scharr3", "sobel5", "prewitt5"])
def test_fused_grey_images_match_two_pass(rng, layout, dtype, filt):
    top = np.iinfo(dtype).max
    for shape in [(1, 1), (3, 5), (9, 16), (17, 18), (24, 37)]:
        img = (rng.random(shape) * top).round().astype(dtype)
        for invert in (False, True):
            for bits in (8, 16, 32):
                kwargs = dict(bits=bits, invert=invert, filter=filt, edge="mirror", strength=5.0)
                got = layout("vector", hn.normal_map, img, **kwargs)
                want = layout("pixel", hn.normal_map, img, **kwargs)
                np.testing.assert_array_equal(got, want, err_msg=f"{shape} {invert} {bits}")
                h = layout("vector", hn.height_from_image, img, invert=invert)
                n = layout("vector", hn.height_to_normal, h, filter=filt, edge="mirror",
                           strength=5.0)
                ref.assert_packs_normals(got, n, hn.pack_normals(n, bits=bits), bits)


def test_colour_and_float_images_match_pixel_kernels(rng, layout):
    # Through the height pass (several channels, sRGB, float16) and the reused scratch buffer:
    # sizes change between calls.
    cases = [((20, 24, 3), np.uint8, {}), ((33, 17, 4), np.uint16, dict(srgb=True)),
             ((18, 40), np.float16, {}), ((40, 33, 2), np.uint8, dict(source="alpha")),
             ((21, 19), np.float32, dict(invert=True)), ((16, 16), np.uint8, dict(srgb=True))]
    for shape, dtype, options in cases:
        x = rng.random(shape)
        img = (x * np.iinfo(dtype).max).astype(dtype) if dtype in (np.uint8, np.uint16) \
            else x.astype(dtype)
        got = layout("vector", hn.normal_map, img, filter="prewitt3", **options)
        want = layout("pixel", hn.normal_map, img, filter="prewitt3", **options)
        np.testing.assert_array_equal(got, want, err_msg=f"{shape} {dtype} {options}")


@pytest.mark.parametrize("filt", ["sobel3", "sobel5", "central"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_fused_colour_images_match_two_pass(rng, layout, dtype, filt):
    # RGB(A) go through the tiled colour kernels on the vector layout and through height.cl +
    # normals.cl on the pixel layout. Widths: one chunk, a shifted last chunk, several
    # work-groups with a short last one (256 columns per group); heights not a multiple of the
    # 16 rows of a group.
    for shape in [(5, 16, 3), (19, 37, 4), (37, 530, 3), (6, 300, 4)]:
        img = (rng.random(shape) * np.iinfo(dtype).max).astype(dtype)
        sources = [("wrap", False, "luminance"), ("clamp", True, "average"),
                   ("mirror", False, "green")]
        if shape[2] == 4:
            sources.append(("wrap", False, "alpha"))
        for edge, invert, source in sources:
            for bits in (8, 16, 32):
                kwargs = dict(bits=bits, invert=invert, source=source, filter=filt, edge=edge,
                              strength=4.0)
                got = layout("vector", hn.normal_map, img, **kwargs)
                want = layout("pixel", hn.normal_map, img, **kwargs)
                np.testing.assert_array_equal(got, want, err_msg=f"{shape} {kwargs}")
        n64 = ref.normals(ref.height(img), strength=4.0, filt=filt, edge="wrap")
        got = layout("vector", hn.normal_map, img, bits=32, filter=filt, strength=4.0)
        np.testing.assert_allclose(got, ref.pack(n64, 32), atol=2e-6)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (2, 2), (5, 16), (9, 33), (40, 64)])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nonfinite_heights_are_found_anywhere(rng, layout, shape, value):
    for _ in range(4):
        h = rng.random(shape).astype(np.float32)
        h[rng.integers(shape[0]), rng.integers(shape[1])] = value
        for filt in ("sobel3", "central", "sobel5"):
            with pytest.raises(ValueError, match="NaN or infinite"):
                layout("vector", hn.height_to_normal, h, filter=filt)
            with pytest.raises(ValueError, match="NaN or infinite"):
                layout("vector", hn.normal_map, h, filter=filt, edge="mirror")


def test_overflowing_finite_heights_are_not_an_error(layout):
    h = np.full((9, 40), 3e38, np.float32)
    h[::2, ::3] = -3e38
    for fn in (hn.height_to_normal, hn.normal_map):
        got = layout("vector", fn, h)
        np.testing.assert_array_equal(got, layout("pixel", fn, h))


@pytest.mark.parametrize("filt", FILTERS)
def test_fast_rows_fall_back_where_a_work_item_overflows(rng, layout, filt):
    # On the AVX2 path a work-item wholly inside the image (16 x 8 pixels, most of these maps)
    # stores its rows without testing l2, then redoes them the careful way where the sum of
    # their l2 is not finite. One spike whose slopes overflow inside one work-item, and a ramp
    # whose every l2 is finite (slope 1.6e18 at the default strength 8: l2 = 1.6e38) but whose
    # sums overflow: the same bits as the per-pixel kernels everywhere, on every path.
    spike = rng.random((40, 96)).astype(np.float32)
    spike[13, 37] = 3e38
    ramp = np.tile(np.arange(96, dtype=np.float32) * np.float32(1.6e18), (40, 1))
    nx = np.float64(hn.settings.DEFAULT_STRENGTH) * 1.6e18
    assert nx * nx < np.finfo(np.float32).max < 8 * nx * nx  # each finite, their sum not
    for h in (spike, ramp, ramp.T.copy()):
        got = layout("vector", hn.height_to_normal, h, filter=filt)
        np.testing.assert_array_equal(got, layout("pixel", hn.height_to_normal, h, filter=filt))
        assert np.isfinite(got).all()
        for bits in (8, 16, 32):
            np.testing.assert_array_equal(
                layout("vector", hn.normal_map, h, filter=filt, bits=bits),
                layout("pixel", hn.normal_map, h, filter=filt, bits=bits))
    nan = spike.copy()
    nan[21, 50] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        layout("vector", hn.normal_map, nan, filter=filt)


def test_tiny_strengths_fall_back_to_exact_kernels(rng, layout):
    # kx * 1/8 would underflow: the vector kernels, which fold the 1/8 into kx, are not used.
    h = (rng.random((8, 40)) * 1e30).astype(np.float32)
    for strength in (1e-38, -3e-39, 1e-45):
        got = layout("vector", hn.normal_map, h, strength=strength, bits=32)
        want = layout("pixel", hn.normal_map, h, strength=strength, bits=32)
        np.testing.assert_array_equal(got, want)


def test_auto_layout_is_vector_on_cpu_and_pixel_elsewhere():
    rt = get_runtime()
    settings = normals.NormalSettings()
    assert normals._vector_layout(rt, settings, "u8") == (rt.cpu and rt.little_endian)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_every_integer_value_gives_the_two_pass_bits(layout, dtype):
    # The fused kernels turn integers into scaled floats with one multiply-add
    # ((2^23 + v) * s - 2^23 * s); every value must give height.cl's v * s exactly.
    top = np.iinfo(dtype).max
    values = np.arange(top + 1, dtype=np.int64)
    grey = values.reshape(-1, 256 if dtype == np.uint8 else 1024).astype(dtype)
    grey = np.repeat(grey, 2, axis=0)  # neighbours differ along both axes
    rgb = np.stack([grey, grey[::-1], np.roll(grey, 7, axis=1)], axis=-1)
    for img in (grey, rgb):
        for invert in (False, True):
            got = layout("vector", hn.normal_map, img, bits=32, invert=invert, strength=50.0)
            want = layout("pixel", hn.normal_map, img, bits=32, invert=invert, strength=50.0)
            np.testing.assert_array_equal(got, want, err_msg=f"{img.shape} {invert}")


_GUARD_SCRIPT = r"""
import ctypes, mmap
import numpy as np
import heightnorm as hn
from heightnorm.maps import normals_launch as normals

PAGE = mmap.PAGESIZE
libc = ctypes.CDLL(None)
libc.mprotect.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]


def guarded(shape, dtype):
    # An array whose last byte is followed by an unreadable page: reading past it crashes.
    n = int(np.prod(shape)) * np.dtype(dtype).itemsize
    pages = -(-n // PAGE) + 1
    m = mmap.mmap(-1, (pages + 1) * PAGE)
    base = ctypes.addressof(ctypes.c_char.from_buffer(m))
    assert libc.mprotect(base + pages * PAGE, PAGE, 0) == 0
    flat = np.frombuffer(m, dtype=np.uint8, count=n, offset=pages * PAGE - n)
    return flat.view(dtype).reshape(shape)


normals.KERNEL_LAYOUT = "vector"
rng = np.random.default_rng(0)
for shape, dtype in [((5, 530, 3), np.uint8), ((7, 20, 3), np.uint8), ((3, 33, 4), np.uint8),
                     ((4, 530, 3), np.uint16), ((6, 17, 4), np.uint16), ((5, 40), np.uint8),
                     ((5, 40), np.uint16), ((5, 40), np.float32)]:
    a = guarded(shape, dtype)
    a[...] = (rng.random(shape) * 200).astype(dtype)
    assert np.array_equal(hn.normal_map(a), hn.normal_map(np.array(a)))
print("ok")
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="mprotect guard page (Linux)")
def test_vector_kernels_read_nothing_past_the_image():
    # The colour kernels load up to 64 values per 16 RGB pixels (48 needed; AVX2: 52 bytes or
    # 50 words); in the image's last row that would
    # pass its end. A guard page after the array turns any such read into a crash (in a child
    # process, which is zero-copy on the CPU device).
    result = subprocess.run([sys.executable, "-c", _GUARD_SCRIPT], capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "ok"


def test_ridges_of_huge_finite_heights_give_finite_signed_normals(layout):
    # Differences of +-3e38 overflow to infinity and their squares too; the normal must still
    # be finite, unit and point away from the rise: -x where the height rises along x.
    step = np.full((20, 40), -3e38, np.float32)
    step[:, 20:] = 3e38
    ridge = np.full((9, 40), 3e38, np.float32)
    ridge[::2, ::3] = -3e38
    for h in (step, ridge, -step, step.T.copy()):
        for name in ("vector", "pixel"):
            n = layout(name, hn.height_to_normal, h, edge="clamp")
            assert np.isfinite(n).all()
            np.testing.assert_allclose(np.linalg.norm(n.astype(np.float64), axis=-1), 1,
                                       atol=1e-6)
            packed = {bits: layout(name, hn.normal_map, h, bits=bits, edge="clamp")
                      for bits in (8, 16, 32)}
            assert np.isfinite(packed[32]).all()
            for bits, p in packed.items():
                ref.assert_packs_normals(p, n, hn.pack_normals(n, bits=bits), bits)
    # the step: flat away from it, fully tilted towards -x (packed 0) on both sides of it
    n = layout("vector", hn.normal_map, step, edge="clamp")
    assert (n[:, 19:21] == (0, 128, 128)).all()
    assert (n[:, :18] == (128, 128, 255)).all() and (n[:, 22:] == (128, 128, 255)).all()
    np.testing.assert_array_equal(n, layout("pixel", hn.normal_map, step, edge="clamp"))
    # a huge but finite slope (its square overflows, the difference does not)
    h = np.tile(np.arange(40, dtype=np.float32) * np.float32(1e30), (9, 1))
    got = layout("vector", hn.height_to_normal, h, edge="clamp", strength=-1e6)
    np.testing.assert_array_equal(got, layout("pixel", hn.height_to_normal, h, edge="clamp",
                                              strength=-1e6))
    np.testing.assert_allclose(got[4, 4], (1, 0, 0), atol=1e-6)


def test_each_cpu_path_builds_with_its_define_and_unknown_paths_are_refused(monkeypatch,
                                                                            cpu_path):
    rt = get_runtime()
    if not rt.cpu:
        pytest.skip("CPU code paths")
    assert rt.cpu_path == (cpu_path if cpu_path != "auto" else cpu.supported_paths(rt.device)[0])
    hn.normal_map(np.zeros((8, 20), np.uint8))
    assert any(f"-D{cpu.CPU_PATHS[rt.cpu_path]}" in what for what in rt.build_logs)
    monkeypatch.setenv(cpu.PATH_ENV, "avx3")
    with pytest.raises(ValueError, match="HEIGHTNORM_CPU_PATH must be one of"):
        hn.normal_map(np.zeros((8, 20), np.uint8))


def test_a_path_the_cpu_cannot_run_is_a_build_error(monkeypatch):
    rt = get_runtime()
    missing = [p for p in cpu.CPU_PATHS if p not in cpu.supported_paths(rt.device)]
    if not rt.cpu or not missing:
        pytest.skip("this CPU runs every path")
    monkeypatch.setenv(cpu.PATH_ENV, missing[0])
    with pytest.raises(hn.KernelBuildError, match=cpu.CPU_PATHS[missing[0]]):
        hn.height_to_normal(np.zeros((4, 40), np.float32), filter="prewitt5", edge="mirror")
