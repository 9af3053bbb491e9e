"""Detail stage (heightnorm.maps.detail): blur, bands, flatten, dequantize vs float64 references."""

import os

import numpy as np
import pytest
import reference as ref

import heightnorm as hn
from heightnorm.cli import main
from heightnorm.maps.detail import (
    DEQUANTIZE_RADIUS,
    DetailSettings,
    gaussian_radius,
    gaussian_weights,
)

EDGES = list(hn.EDGES)
# Interior and border code paths, a width that is not a multiple of 8, and images smaller than
# every radius (edge_index maps any index).
SHAPES = [(48, 83), (19, 26), (5, 3), (1, 7), (3, 1), (1, 1), (2, 2)]
# 32 float32 iterations of dequantize vs float64: 1e-5 is 0.003 of an 8-bit level.
DQ_ATOL = 1e-5


def angles(a, b):
    """Degrees between unit-vector fields a and b."""
    cos = np.sum(np.asarray(a, np.float64) * np.asarray(b, np.float64), axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


# -- blur ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("sigma", [0.5, 1.0, 2.5, 6.0])
def test_blur_matches_scipy(rng, edge, shape, sigma):
    h = rng.random(shape).astype(np.float32)
    got = hn.blur_height(h, sigma=sigma, edge=edge)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, ref.gaussian(h, sigma, edge), atol=1e-6, rtol=0)


def test_weights_and_radius_are_scipys():
    from scipy import ndimage
    for sigma in (0.3, 1.0, 1.7, 4.0, 16.0):
        r = gaussian_radius(sigma)
        assert r == int(4 * sigma + 0.5)
        delta = np.zeros(2 * r + 41)
        delta[r + 20] = 1.0
        want = ndimage.gaussian_filter1d(delta, sigma, mode="constant")[20:20 + 2 * r + 1]
        np.testing.assert_allclose(gaussian_weights(sigma), want, atol=1e-7, rtol=0)
    assert gaussian_radius(0.1) == 0 and gaussian_weights(0.1).tolist() == [1.0]


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", [(40, 57), (3, 2)])
def test_blur_of_constant_is_constant(edge, shape):
    h = np.full(shape, 0.37, np.float32)
    for sigma in (0.7, 3.0, 20.0):
        np.testing.assert_allclose(hn.blur_height(h, sigma=sigma, edge=edge), 0.37, rtol=1e-6,
                                   atol=0)


@pytest.mark.parametrize("options", [dict(blur=2.5), dict(detail=(0.5, 2.0, 1.0, 3.0)),
                                     dict(flatten=9.0), dict(dequantize=True)])
def test_wrap_is_shift_equivariant_bit_for_bit(rng, options):
    # Shifting moves pixels between the vector interior kernels and the scalar border kernels;
    # both do the same operations in the same order, so the bits agree.
    h = (np.round(rng.random((40, 75)) * 6) / 255).astype(np.float32)
    base = hn.filter_height(h, edge="wrap", **options)
    for shift in ((3, -5), (17, 29), (0, 1)):
        moved = hn.filter_height(np.roll(h, shift, axis=(0, 1)), edge="wrap", **options)
        np.testing.assert_array_equal(moved, np.roll(base, shift, axis=(0, 1)))


# -- detail bands and flatten -------------------------------------------------------------------

@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("weights", [(0.5, 1.0, 2.0, 3.0), (2.0, 1.0, 1.0, 1.0),
                                     (0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 0.0),
                                     (-1.0, 4.0, 0.25, 1.5)])
def test_detail_bands_match_reference(rng, edge, weights):
    h = rng.random((45, 67)).astype(np.float32)
    got = hn.filter_height(h, detail=weights, edge=edge)
    np.testing.assert_allclose(got, ref.detail_bands(h, weights, edge), atol=2e-6, rtol=0)


def test_detail_bands_sum_to_the_height():
    # The reference's band split is exact: all-ones bands are the height (float64 rounding).
    h = np.random.default_rng(3).random((20, 30))
    np.testing.assert_allclose(ref.detail_bands(h, (1, 1, 1, 1), "wrap"), h, atol=1e-12)


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", [(50, 61), (4, 3)])
def test_flatten_matches_reference(rng, edge, shape):
    h = rng.random(shape).astype(np.float32)
    got = hn.filter_height(h, flatten=12.0, edge=edge)
    np.testing.assert_allclose(got, h - ref.gaussian(h, 12.0, edge), atol=1e-6, rtol=0)


def test_flatten_removes_a_baked_in_gradient():
    rows, cols = np.mgrid[0:128, 0:128]
    detail = 0.05 * np.sin(cols * 0.9) * np.cos(rows * 0.7)
    shading = 0.5 * np.exp(-((cols - 40.0) ** 2 + (rows - 90.0) ** 2) / (2 * 45.0 ** 2))
    n_detail = hn.height_to_normal(detail, edge="mirror")
    plain = hn.height_to_normal(detail + shading, edge="mirror")
    flat = hn.height_to_normal(detail + shading, edge="mirror", flatten=16.0)
    inner = np.s_[24:-24, 24:-24]
    assert angles(flat, n_detail)[inner].mean() < 0.35 * angles(plain, n_detail)[inner].mean()


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", [(44, 51), (3, 5), (1, 1)])
def test_chain_order_matches_reference(rng, edge, shape):
    h = (np.round(rng.random(shape) * 9) / 255).astype(np.float32)
    got = hn.filter_height(h, dequantize=True, flatten=15.0, blur=1.5,
                           detail=(1.0, 2.0, 0.5, 1.0), edge=edge)
    want = ref.dequantize(h, 1 / 255, edge)
    want = want - ref.gaussian(want, 15.0, edge)
    want = ref.gaussian(want, 1.5, edge)
    want = ref.detail_bands(want, (1.0, 2.0, 0.5, 1.0), edge)
    np.testing.assert_allclose(got, want, atol=DQ_ATOL, rtol=0)


# -- dequantize ---------------------------------------------------------------------------------

@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", SHAPES)
def test_dequantize_matches_reference(rng, edge, shape):
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    smooth = 0.4 + (0.3 * cols + 0.2 * rows + 25.0 * (cols > shape[1] // 2)) / 255
    h = np.round((smooth + rng.normal(0, 0.6 / 255, shape)) * 255) / 255
    h = h.astype(np.float32)
    got = hn.filter_height(h, dequantize=True, edge=edge)
    np.testing.assert_allclose(got, ref.dequantize(h, 1 / 255, edge), atol=DQ_ATOL, rtol=0)


def dequantize_on_device(h, *, srgb, invert, edge):
    """The dequantize stage as normal_map runs it for an 8-bit image with ``srgb`` / ``invert``."""
    import pyopencl as cl

    from heightnorm.cl.runtime import get_runtime
    from heightnorm.maps.detail import enqueue_detail
    rt = get_runtime()
    out = np.empty_like(h)
    src, dst = rt.input_buffer(h), rt.output_buffer(out)
    result, events = enqueue_detail(rt, src, h.shape, DetailSettings(dequantize=True), edge=edge,
                                    level=1 / 255, srgb=srgb, invert=invert)
    copy = cl.enqueue_copy(rt.queue, dst, result, byte_count=out.nbytes, wait_for=events)
    rt.read_into(out, dst, wait_for=[copy])
    return out


@pytest.mark.parametrize("srgb", [False, True])
@pytest.mark.parametrize("invert", [False, True])
def test_dequantize_stays_within_half_a_level(rng, srgb, invert):
    image = rng.integers(0, 256, (37, 45), dtype=np.uint8)
    image[:, 20:] = (np.arange(25) * 0.3 + 100).astype(np.uint8)  # a gentle 8-bit ramp
    h = hn.height_from_image(image, srgb=srgb, invert=invert)
    # The heights the stored levels stand for: level +- 1/2, decoded with srgb.
    lo, hi = ref.dequantize_bounds(h, 1 / 255, srgb=srgb, invert=invert)
    out = dequantize_on_device(h, srgb=srgb, invert=invert, edge="clamp")
    assert np.all(out >= lo - 1e-6) and np.all(out <= hi + 1e-6)
    assert np.abs(out - h).max() > 0.3 * (hi - lo).min()  # and it did act
    want = ref.dequantize(h, 1 / 255, "clamp", srgb=srgb, invert=invert)
    np.testing.assert_allclose(out, want, atol=DQ_ATOL, rtol=0)
    # The image pipeline runs the same stage with these bounds.
    got = hn.normal_map(image, bits=32, srgb=srgb, invert=invert, edge="clamp", dequantize=True)
    n = hn.height_to_normal(out, edge="clamp")
    ref.assert_packs_normals(got, n, hn.pack_normals(n, bits=32), 32)


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0])
def test_dequantized_8bit_ramp_normals_within_half_a_degree(angle):
    # 0.3 levels per pixel: the 8-bit staircase has a step every ~3 pixels, which the plain
    # derivative turns into stripes; dequantize restores the ramp.
    rows, cols = np.mgrid[0:160, 0:160].astype(np.float64)
    a, b = np.cos(np.radians(angle)) * 0.3 / 255, np.sin(np.radians(angle)) * 0.3 / 255
    true = 0.2 + a * cols + b * rows
    image = np.round(true * 255).astype(np.uint8)
    s = 50.0
    want = np.array([-s * a, s * b, 1.0]) / np.sqrt((s * a) ** 2 + (s * b) ** 2 + 1)
    inner = np.s_[24:-24, 24:-24]  # away from the clamped borders, where the ramp ends
    plain = hn.normal_map(image, bits=32, strength=s, edge="clamp") * 2 - 1
    fixed = hn.normal_map(image, bits=32, strength=s, edge="clamp", dequantize=True) * 2 - 1
    err_plain = angles(plain, want)[inner]
    err_fixed = angles(fixed, want)[inner]
    print(f"ramp {angle} deg: plain max {err_plain.max():.3f} mean {err_plain.mean():.3f}; "
          f"dequantized max {err_fixed.max():.3f} mean {err_fixed.mean():.3f} degrees")
    assert err_plain.max() > 3.0  # stripes
    assert err_fixed.max() < 0.5
    # The same through height_to_normal on the float height (1/255 levels assumed).
    n = hn.height_to_normal(hn.height_from_image(image), strength=s, edge="clamp",
                            dequantize=True)
    assert angles(n, want)[inner].max() < 0.5


def test_dequantize_keeps_strong_edges():
    h = np.zeros((32, 32), np.float32)
    h[:, 16:] = 40 / 255
    out = hn.filter_height(h, dequantize=True, edge="clamp")
    np.testing.assert_array_equal(out, h)  # flat sides, a step of many levels: nothing to do


def test_dequantize_level_follows_the_input_dtype():
    ramp16 = (np.arange(64, dtype=np.float64) * 40.3).astype(np.uint16)[None, :].repeat(8, 0)
    plain = hn.normal_map(ramp16, bits=32, strength=300)
    fixed = hn.normal_map(ramp16, bits=32, strength=300, dequantize=True)
    # 16-bit levels are 1/65535: the result moves by far less than an 8-bit level would allow.
    assert 0 < np.abs(fixed - plain).max() < 1e-3


# -- defaults and settings ----------------------------------------------------------------------

def test_default_settings_reproduce_plain_normals_exactly(rng):
    image = rng.integers(0, 256, (33, 47, 3), dtype=np.uint8)
    h = rng.random((33, 47)).astype(np.float32)
    for bits in (8, 16, 32):
        plain = hn.normal_map(image, bits=bits)
        for options in (dict(), dict(blur=0.0, detail=None, flatten=None, dequantize=False),
                        dict(detail=(1, 1, 1, 1)), dict(flatten=0.0), dict(blur=0.1)):
            np.testing.assert_array_equal(hn.normal_map(image, bits=bits, **options), plain)
    plain = hn.height_to_normal(h)
    np.testing.assert_array_equal(hn.height_to_normal(h, detail=[1.0, 1.0, 1.0, 1.0]), plain)
    np.testing.assert_allclose(plain, ref.normals(h), atol=2e-6)
    np.testing.assert_array_equal(hn.filter_height(h), h)


def test_detail_equals_normals_of_the_filtered_height(rng):
    image = rng.integers(0, 256, (30, 41), dtype=np.uint8)
    options = dict(blur=1.2, detail=(0.5, 1.5, 1.0, 2.0), flatten=10.0, dequantize=True)
    h = hn.filter_height(hn.height_from_image(image), edge="mirror", **options)
    n = hn.height_to_normal(h, edge="mirror", strength=5.0)
    got = hn.normal_map(image, bits=16, edge="mirror", strength=5.0, **options)
    ref.assert_packs_normals(got, n, hn.pack_normals(n, bits=16), 16)


def test_settings_radius():
    assert DetailSettings().radius == 0 and not DetailSettings().active
    assert DetailSettings(blur=2.0).radius == 8
    assert DetailSettings(flatten=10.0, blur=1.0).radius == 44
    assert DetailSettings(detail=(1, 1, 1, 0.5)).radius == 32  # h' = h - G4 / 2 + G8 / 2
    assert DetailSettings(detail=(2, 1, 1, 1)).radius == 4  # only G1: h' = 2h - G1
    assert DetailSettings(detail=(0.5, 1, 2, 1)).radius == 16  # G1, G2, G4
    assert DetailSettings(dequantize=True).radius == DEQUANTIZE_RADIUS == 128
    assert DetailSettings(detail=(1, 1, 1, 1)) == DetailSettings()


@pytest.mark.parametrize("edge, strategy", [("wrap", "mapped"), ("mirror", "mapped"),
                                            ("clamp", "cut"), ("mirror", "cut")])
def test_bands_with_the_radius_halo_equal_the_whole_image(rng, edge, strategy):
    # What a streamed / tiled pipeline does: each band carries radius + filter-radius rows of
    # context and keeps its middle rows. Beyond the image's top and bottom the context rows are
    # either mapped by the edge rule ("mapped": exact for wrap; for mirror equal up to rounding,
    # as dequantize then sums reflected taps in another order) or left out so the kernels apply
    # the rule at the true border ("cut": exact for clamp and mirror). Clamp's repeated border
    # row does not commute with a blur, so mapped rows would differ near the border once a detail
    # stage runs before the normals.
    h = (np.round(rng.random((150, 37)) * 5) / 255).astype(np.float32)
    options = dict(blur=1.5, detail=(0.5, 2.0, 1.0, 1.5), flatten=6.0, dequantize=True)
    whole = hn.height_to_normal(h, edge=edge, filter="sobel5", **options)
    halo = DetailSettings(**options).radius + hn.FILTERS["sobel5"]
    for y0, y1 in ((0, 50), (50, 97), (97, 150)):
        if strategy == "mapped":
            rows = ref.edge_indices(np.arange(y0 - halo, y1 + halo), h.shape[0], edge)
            top = halo
        else:
            rows = np.arange(max(0, y0 - halo), min(h.shape[0], y1 + halo))
            top = y0 - rows[0]
        band = hn.height_to_normal(h[rows], edge=edge, filter="sobel5", **options)
        if (edge, strategy) == ("mirror", "mapped"):
            np.testing.assert_allclose(band[top:top + y1 - y0], whole[y0:y1], atol=1e-6)
        else:
            np.testing.assert_array_equal(band[top:top + y1 - y0], whole[y0:y1])


@pytest.mark.parametrize("kwargs, words", [
    (dict(blur=-1.0), "blur"), (dict(blur=float("nan")), "blur"), (dict(blur=1e4), "blur"),
    (dict(blur=float("inf")), "blur"), (dict(flatten=-2.0), "flatten"),
    (dict(detail=(1, 2, 3)), "4 weights"), (dict(detail=(1, 2, 3, float("nan"))), "finite"),
])
def test_bad_values_raise_value_error(kwargs, words):
    h = np.zeros((4, 4), np.float32)
    for fn in (hn.height_to_normal, hn.normal_map, hn.filter_height):
        with pytest.raises(ValueError, match=words):
            fn(h, **kwargs)


@pytest.mark.parametrize("kwargs, words", [
    (dict(blur="1"), "blur"), (dict(blur=True), "blur"), (dict(detail="1,1,1,1"), "detail"),
    (dict(detail=(1, "2", 3, 4)), "detail"), (dict(dequantize="yes"), "dequantize"),
    (dict(dequantize=1), "dequantize"), (dict(flatten=[3]), "flatten"),
])
def test_bad_types_raise_type_error(kwargs, words):
    with pytest.raises(TypeError, match=words):
        hn.normal_map(np.zeros((4, 4), np.uint8), **kwargs)


def test_blur_height_validates_sigma():
    with pytest.raises(ValueError, match="sigma"):
        hn.blur_height(np.zeros((3, 3)), sigma=-1)
    with pytest.raises(ValueError, match="edge"):
        hn.blur_height(np.zeros((3, 3)), sigma=1, edge="repeat")


# -- photos -------------------------------------------------------------------------------------

def test_blur_smooths_the_normals_of_a_noisy_photo():
    skdata = pytest.importorskip("skimage.data")
    clean = skdata.gravel().astype(np.float64) / 255
    noisy = np.clip(clean + np.random.default_rng(7).normal(0, 8 / 255, clean.shape), 0, 1)
    image = np.round(noisy * 255).astype(np.uint8)

    def roughness(n):  # mean angle between neighbouring normals, degrees
        return 0.5 * (angles(n[:, 1:], n[:, :-1]).mean() + angles(n[1:], n[:-1]).mean())

    rough, noise_err = {}, {}
    for sigma in (0.0, 1.0, 2.0):
        n = hn.unpack_normals(hn.normal_map(image, bits=16, blur=sigma))
        rough[sigma] = roughness(n)
        # The noise's share: vs the noise-free photo's normals with the same blur.
        noise_err[sigma] = angles(n, hn.height_to_normal(clean, blur=sigma)).mean()
    print("blur sigma: roughness / noise error (deg):",
          {k: (round(float(rough[k]), 2), round(float(noise_err[k]), 2)) for k in rough})
    assert rough[1.0] < 0.6 * rough[0.0] and rough[2.0] < 0.5 * rough[1.0]
    assert noise_err[1.0] < 0.5 * noise_err[0.0] and noise_err[2.0] < 0.5 * noise_err[1.0]


# -- command line -------------------------------------------------------------------------------

def test_cli_detail_options_end_to_end(sample, tmp_path):
    out = tmp_path / "n.png"
    args = ["normal", str(sample), "-o", str(out), "-q", "--blur", "1.5", "--detail",
            "0.5, 1,2,1.5", "--flatten", "32", "--dequantize", "--edge", "mirror"]
    assert main(args) == 0
    want = hn.normal_map(hn.read_image(sample), blur=1.5, detail=(0.5, 1, 2, 1.5), flatten=32,
                         dequantize=True, edge="mirror")
    np.testing.assert_array_equal(hn.read_image(out), want)
    plain = tmp_path / "p.png"
    assert main(["normal", str(sample), "-o", str(plain), "-q", "--blur", "0", "--detail",
                 "1,1,1,1"]) == 0
    np.testing.assert_array_equal(hn.read_image(plain), hn.normal_map(hn.read_image(sample)))


@pytest.mark.parametrize("args, words", [
    (["--blur", "-1"], "argument --blur: must be a sigma"),
    (["--blur", "abc"], "argument --blur: not a number"),
    (["--blur", "inf"], "argument --blur"), (["--flatten", "nan"], "argument --flatten"),
    (["--flatten", "5000"], "argument --flatten"),
    (["--detail", "1,2,3"], "argument --detail: must be 4 comma-separated"),
    (["--detail", "1,x,3,4"], "argument --detail: not a number: 'x'"),
    (["--detail", "1,2,3,inf"], "argument --detail: weights must be finite"),
])
def test_cli_bad_detail_values(args, words, capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(["normal", str(tmp_path / "x.png"), *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("heightnorm normal: error: argument")
    assert os.listdir(tmp_path) == []


def test_cli_help_lists_detail_options(capsys):
    with pytest.raises(SystemExit):
        main(["normal", "--help"])
    text = capsys.readouterr().out
    for option in ("--blur SIGMA", "--detail W0,W1,W2,W3", "--flatten SIGMA", "--dequantize"):
        assert option in text
