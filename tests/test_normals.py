"""height_to_normal / normal_map against float64 references and analytic surfaces."""

import numpy as np
import pytest
import reference as ref

import heightnorm as hn

FILTERS = list(hn.FILTERS)
EDGES = list(hn.EDGES)


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", [(37, 53), (5, 4), (1, 7), (3, 1), (1, 1), (2, 2)])
def test_matches_reference(rng, filt, edge, shape):
    h = rng.random(shape).astype(np.float32)
    got = hn.height_to_normal(h, strength=3.0, filter=filt, edge=edge)
    want = ref.normals(h, strength=3.0, filt=filt, edge=edge)
    assert got.dtype == np.float32 and got.shape == shape + (3,)
    np.testing.assert_allclose(got, want, atol=2e-6, rtol=0)


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("edge", EDGES)
def test_ramp_slopes_are_exact(filt, edge):
    a, b = 0.013, -0.007
    rows, cols = np.mgrid[0:24, 0:31]
    h = (a * cols + b * rows).astype(np.float64)
    s = 5.0
    n = hn.height_to_normal(h, strength=s, filter=filt, edge=edge)
    r = hn.FILTERS[filt]
    inner = n[r:-r, r:-r]  # away from the border, where every edge mode sees the ramp
    want = np.array([-s * a, s * b, 1.0]) / np.sqrt((s * a) ** 2 + (s * b) ** 2 + 1)
    np.testing.assert_allclose(inner.reshape(-1, 3), np.broadcast_to(want, (inner.size // 3, 3)),
                               atol=2e-6)


def test_sine_surface_analytic_normals():
    # z = A sin(kx) cos(ky), finely sampled, one full period so wrap is exact.
    n_pix, A = 512, 4.0
    k = 2 * np.pi / n_pix
    y, x = np.mgrid[0:n_pix, 0:n_pix].astype(np.float64)
    h = A * np.sin(k * x) * np.cos(k * y)
    dzdx = A * k * np.cos(k * x) * np.cos(k * y)
    dzdy = -A * k * np.sin(k * x) * np.sin(k * y)
    want = np.stack([-dzdx, dzdy, np.ones_like(h)], -1)
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    for filt in FILTERS:
        got = hn.height_to_normal(h, strength=1.0, filter=filt, edge="wrap").astype(np.float64)
        angle = np.degrees(np.arccos(np.clip(np.sum(got * want, -1), -1, 1)))
        assert angle.mean() < 0.01, (filt, angle.mean())


def test_hemisphere_points_outward():
    n_pix, radius = 101, 40.0
    y, x = np.mgrid[0:n_pix, 0:n_pix].astype(np.float64) - 50
    h = np.sqrt(np.clip(radius**2 - x**2 - y**2, 0, None))
    n = hn.height_to_normal(h, strength=1.0, filter="central", edge="clamp")
    inside = (x**2 + y**2) < (0.8 * radius) ** 2
    # Outward in image terms: x grows to the right, image y grows downward, so OpenGL's +y is up.
    want = np.stack([x, -y, h], -1) / radius
    cosang = np.sum(n * want, -1)[inside]
    assert cosang.min() > 0.999
    right, left = n[50, 80], n[50, 20]
    top, bottom = n[20, 50], n[80, 50]
    assert right[0] > 0.5 and left[0] < -0.5  # red bright on the right side
    assert top[1] > 0.5 and bottom[1] < -0.5  # green bright on the upper side (OpenGL)


def test_conventions_and_inversions(rng):
    h = rng.random((16, 19))
    base = hn.height_to_normal(h)
    dx = hn.height_to_normal(h, convention="directx")
    np.testing.assert_array_equal(dx[..., 0], base[..., 0])
    np.testing.assert_array_equal(dx[..., 1], -base[..., 1])
    np.testing.assert_array_equal(dx[..., 2], base[..., 2])
    ix = hn.height_to_normal(h, invert_x=True)
    np.testing.assert_array_equal(ix * [-1, 1, 1], base)
    iy = hn.height_to_normal(h, invert_y=True)
    np.testing.assert_array_equal(iy * [1, -1, 1], base)
    neg = hn.height_to_normal(h, strength=-hn.DEFAULT_STRENGTH)
    np.testing.assert_array_equal(neg * [-1, -1, 1], base)
    both = hn.height_to_normal(h, convention="directx", invert_y=True)
    np.testing.assert_array_equal(both, base)


@pytest.mark.parametrize("filt", FILTERS)
def test_wrap_is_shift_equivariant(rng, filt):
    h = rng.random((23, 29)).astype(np.float32)
    rolled = hn.height_to_normal(np.roll(h, (5, -7), axis=(0, 1)), filter=filt, edge="wrap")
    np.testing.assert_array_equal(rolled, np.roll(hn.height_to_normal(h, filter=filt),
                                                  (5, -7), axis=(0, 1)))


def test_constant_height_is_flat():
    n = hn.height_to_normal(np.full((9, 9), 0.3, np.float32), filter="sobel5", edge="mirror")
    np.testing.assert_array_equal(n, np.broadcast_to([0, 0, 1], n.shape))


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("filt", ["sobel3", "sobel5"])
def test_normal_map_equals_pack_of_normals(rng, bits, filt):
    img = (rng.random((40, 33)) * 255).astype(np.uint8)
    packed = hn.normal_map(img, bits=bits, filter=filt, edge="clamp", strength=2.5)
    h = hn.height_from_image(img)
    n = hn.height_to_normal(h, filter=filt, edge="clamp", strength=2.5)
    ref.assert_packs_normals(packed, n, hn.pack_normals(n, bits=bits), bits)
    n64 = ref.normals(ref.height(img), strength=2.5, filt=filt, edge="clamp")
    want = ref.pack(n64, bits)
    if bits == 32:
        np.testing.assert_allclose(packed, want, atol=2e-6)
    else:
        # Exact, except where the float64 value lies within float32 noise of a rounding tie.
        level = (n64 + 1) / 2 * (2**bits - 1)
        near_tie = np.abs(level - np.floor(level) - 0.5) < 0.02
        assert np.abs(packed.astype(int) - want.astype(int)).max() <= 1
        np.testing.assert_array_equal(packed[~near_tie], want[~near_tie])


def test_normal_map_colour_image_all_options(rng):
    img = (rng.random((20, 24, 4)) * 65535).astype(np.uint16)
    for source in hn.SOURCES:
        got = hn.normal_map(img, bits=32, source=source, srgb=True, invert=True,
                            filter="scharr3", edge="mirror", convention="directx")
        h = ref.height(img, source=source, srgb=True, invert=True)
        want = ref.pack(ref.normals(h, filt="scharr3", edge="mirror", convention="directx"), 32)
        np.testing.assert_allclose(got, want, atol=3e-6, err_msg=source)


@pytest.mark.parametrize("kwargs, exc, words", [
    (dict(strength=float("nan")), ValueError, "strength"),
    (dict(strength=float("inf")), ValueError, "strength"),
    (dict(strength="8"), TypeError, "strength"),
    (dict(filter="sobel7"), ValueError, "filter"),
    (dict(edge="repeat"), ValueError, "edge"),
    (dict(convention="vulkan"), ValueError, "convention"),
])
def test_bad_options(kwargs, exc, words):
    with pytest.raises(exc, match=words):
        hn.height_to_normal(np.zeros((4, 4), np.float32), **kwargs)
    with pytest.raises(exc, match=words):
        hn.normal_map(np.zeros((4, 4), np.uint8), **kwargs)


@pytest.mark.parametrize("height, exc", [
    (np.zeros((4, 4), np.uint8), TypeError),
    (np.zeros((4, 4), bool), TypeError),
    (np.zeros((4, 4), complex), TypeError),
    (np.zeros((4, 4, 3), np.float32), ValueError),
    (np.zeros((0, 4), np.float32), ValueError),
    (np.array([[0.0, np.nan]]), ValueError),
    ([[0.0, 1.0]], TypeError),
])
def test_bad_heights(height, exc):
    with pytest.raises(exc):
        hn.height_to_normal(height)


def test_noncontiguous_readonly_bigendian(rng):
    h = rng.random((30, 40))
    want = hn.height_to_normal(h)
    view = np.asfortranarray(h)
    view.flags.writeable = False
    np.testing.assert_array_equal(hn.height_to_normal(view), want)
    np.testing.assert_array_equal(hn.height_to_normal(h.astype(">f8")), want)
    big = np.zeros((60, 80))
    big[::2, ::2] = h
    np.testing.assert_array_equal(hn.height_to_normal(big[::2, ::2]), want)


def test_bad_bits():
    with pytest.raises(ValueError, match="bits"):
        hn.normal_map(np.zeros((4, 4), np.uint8), bits=12)
