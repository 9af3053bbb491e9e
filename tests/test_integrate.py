"""normal_to_height: the least-squares inverse of height_to_normal, against float64 references."""

import numpy as np
import pytest
import reference as ref

import heightnorm as hn
from heightnorm.maps.integrate import forward_slopes

FILTERS = tuple(hn.FILTERS)
EDGES = ("wrap", "mirror", "clamp")


def modes_height(shape, edge, seed=0, amplitude=0.05, kmax=4):
    """A smooth height built from the basis the edge mode's solver diagonalises in, with low
    frequencies only (nothing on any filter's null frequencies)."""
    rng = np.random.default_rng(seed)
    h, w = shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    out = np.zeros(shape)
    for _ in range(6):
        ky, kx = rng.integers(1, kmax, 2)
        a = rng.normal()
        if edge == "wrap":
            out += a * np.sin(2 * np.pi * (kx * x / w + ky * y / h) + rng.uniform(0, 6))
        elif edge == "mirror":  # whole-sample symmetric: cos(pi k n / (N - 1))
            out += a * np.cos(np.pi * kx * x / (w - 1)) * np.cos(np.pi * ky * y / (h - 1))
        else:  # half-sample symmetric: cos(pi k (n + 1/2) / N)
            out += a * np.cos(np.pi * kx * (x + 0.5) / w) * np.cos(np.pi * ky * (y + 0.5) / h)
    return amplitude * out


def smooth_height(shape):
    y, x = np.mgrid[0:shape[0], 0:shape[1]] / 64.0
    return 0.3 * np.sin(1.3 * x + 0.4) * np.cos(0.7 * y - 0.2) + 0.025 * x * y


def angle_degrees(a, b):
    a, b = a.astype(np.float64), b.astype(np.float64)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=2), np.sum(a * b, axis=2)))


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (1, 9)])
def test_tiny_maps(shape):
    h = (np.random.default_rng(2).random(shape) * 0.1).astype(np.float32)
    for filt in ("central", "sobel5"):
        back = hn.normal_to_height(hn.height_to_normal(h, filter=filt), filter=filt)
        assert back.shape == shape and np.isfinite(back).all()


def test_model_is_the_forward_filter():
    h = np.random.default_rng(1).random((11, 13))
    for filt in FILTERS:
        for edge in EDGES:
            got = forward_slopes(h, filter=filt, edge=edge)
            want = ref.slopes(h, filt, edge)
            np.testing.assert_allclose(got[0], want[0], atol=1e-13)
            np.testing.assert_allclose(got[1], want[1], atol=1e-13)


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("filt", FILTERS)
def test_round_trip_float(filt, edge):
    h = modes_height((48, 64), edge).astype(np.float32)
    n = hn.height_to_normal(h, filter=filt, edge=edge)
    back = hn.normal_to_height(n, filter=filt, edge=edge)
    assert back.dtype == np.float32 and back.shape == h.shape
    assert abs(float(back.mean())) < 1e-6
    iterative = edge == "clamp" and hn.FILTERS[filt] == 2
    # float32 accuracy; the 5x5 filters' 4th-order zero at Nyquist amplifies float32 rounding
    tol = 2e-3 if iterative else (2e-4 if filt == "sobel5" else 2e-5)
    err = np.abs(back - (h - h.mean())).max() / np.ptp(h)
    assert err < tol, err
    again = hn.height_to_normal(back, filter=filt, edge=edge)
    assert angle_degrees(again, n).mean() < (0.01 if iterative else 0.001)


@pytest.mark.parametrize("edge", ["wrap", "clamp"])
@pytest.mark.parametrize("filt", ["central", "sobel3", "prewitt5"])
def test_least_squares_of_inconsistent_slopes(filt, edge):
    """Random slopes (no height has them): the result is the float64 least-squares solution
    (minimum norm, zero mean). wrap's DFT and clamp's DCT-II are orthogonal, so the diagonal
    solve is the unweighted least squares; clamp with 5x5 filters goes through CG."""
    shape = (10, 12)
    rng = np.random.default_rng(3)
    p, q = rng.normal(size=shape) * 0.05, rng.normal(size=shape) * 0.05
    n = np.dstack([-8 * p, 8 * q, np.ones(shape)])
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    got = hn.normal_to_height(n.astype(np.float32), filter=filt, edge=edge)
    size = shape[0] * shape[1]
    a = np.zeros((2 * size, size))
    for k in range(size):
        e = np.zeros(size)
        e[k] = 1.0
        dx, dy = ref.slopes(e.reshape(shape), filt, edge)
        a[:size, k], a[size:, k] = dx.ravel(), dy.ravel()
    # the solver zeroes responses below 1e-9 of the peak: do the same with rcond
    want, *_ = np.linalg.lstsq(a, np.concatenate([p.ravel(), q.ravel()]), rcond=3e-5)
    want = want.reshape(shape) - want.mean()
    np.testing.assert_allclose(got, want, atol=2e-3 * np.abs(want).max())


@pytest.mark.parametrize("edge", EDGES)
def test_quantised_8bit_within_one_percent(edge):
    h = smooth_height((256, 256)) if edge != "wrap" else modes_height((256, 256), "wrap", 5,
                                                                     0.15)
    packed = hn.pack_normals(hn.height_to_normal(h.astype(np.float32), edge=edge))
    back = hn.normal_to_height(packed, edge=edge)
    rms = np.sqrt(np.mean((back - (h - h.mean())) ** 2)) / np.ptp(h)
    assert rms < 0.01, rms
    plain = hn.normal_to_height(packed, edge=edge, regularization=0)
    assert np.sqrt(np.mean((plain - (h - h.mean())) ** 2)) / np.ptp(h) > rms


def test_16bit_map_is_closer_than_8bit():
    h = modes_height((128, 128), "wrap", 2, 0.15).astype(np.float32)
    n = hn.height_to_normal(h)
    errs = [np.sqrt(np.mean((hn.normal_to_height(hn.pack_normals(n, bits=b)) - h + h.mean())
                            ** 2)) for b in (8, 16)]
    assert errs[1] < errs[0] / 20


@pytest.mark.parametrize("options", [dict(convention="directx"), dict(invert_x=True),
                                     dict(invert_y=True, strength=-3.0),
                                     dict(strength=2.5, filter="scharr3", edge="mirror")])
def test_options_match_the_forward_ones(options):
    edge = options.get("edge", "wrap")
    h = modes_height((32, 40), edge, 4).astype(np.float32)
    back = hn.normal_to_height(hn.height_to_normal(h, **options), **options)
    np.testing.assert_allclose(back, h - h.mean(), atol=2e-5 * np.ptp(h))


def test_encodings_packed_float_two_channel_and_alpha():
    h = modes_height((32, 32), "wrap", 6).astype(np.float32)
    n = hn.height_to_normal(h)
    unit = hn.normal_to_height(n)
    packed_float = hn.normal_to_height(hn.pack_normals(n, bits=32), float_encoding="packed")
    np.testing.assert_allclose(packed_float, unit, atol=1e-5 * np.ptp(h))
    p16 = hn.pack_normals(n, bits=16)
    two = hn.normal_to_height(p16[..., :2])
    rgba = np.dstack([p16, np.full(h.shape, 7, np.uint16)])
    np.testing.assert_allclose(two, hn.normal_to_height(p16), atol=1e-3 * np.ptp(h))
    np.testing.assert_array_equal(hn.normal_to_height(rgba), hn.normal_to_height(p16))


def test_truncated_flat_bias_and_its_removal():
    y, x = np.mgrid[0:64, 0:64] - 31.5  # a centred bump: no mean slope of its own
    h = (0.5 * np.exp(-(x**2 + y**2) / 200.0)).astype(np.float32)
    n = hn.height_to_normal(h, edge="clamp")
    truncated = np.floor((n + 1) / 2 * 255).astype(np.uint8)  # flat -> 127: a slope bias
    biased = hn.normal_to_height(truncated, edge="clamp")
    fixed = hn.normal_to_height(truncated, edge="clamp", remove_slope_bias=True)
    target = h - h.mean()
    # the bias is half a level of slope everywhere: a ramp across the image
    assert np.abs(biased - target).max() > 3 * np.abs(fixed - target).max()


def test_weights_ignore_unreliable_pixels():
    h = modes_height((48, 48), "wrap", 7).astype(np.float32)
    n = hn.height_to_normal(h).copy()
    n[20:28, 20:28] = (0.0, 0.6, 0.8)  # a painted blob
    weights = np.ones(h.shape)
    weights[19:29, 19:29] = 0.0
    plain = hn.normal_to_height(n)
    weighted = hn.normal_to_height(n, weights=weights)
    target = h - h.mean()
    assert np.abs(weighted - target).max() < 0.2 * np.abs(plain - target).max()


def test_errors_name_the_argument():
    n = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(ValueError, match="strength"):
        hn.normal_to_height(n, strength=0)
    with pytest.raises(ValueError, match="filter"):
        hn.normal_to_height(n, filter="sobel7")
    with pytest.raises(ValueError, match="edge"):
        hn.normal_to_height(n, edge="repeat")
    with pytest.raises(ValueError, match="normals"):
        hn.normal_to_height(np.zeros((8, 8), np.uint8))
    with pytest.raises(TypeError, match="normals"):
        hn.normal_to_height(np.zeros((8, 8, 3), np.int32))
    with pytest.raises(ValueError, match="weights"):
        hn.normal_to_height(n, weights=np.ones((4, 4)))
    with pytest.raises(ValueError, match="regularization"):
        hn.normal_to_height(n, regularization=-1)
    with pytest.raises(ValueError, match="too small for edge='mirror'"):
        hn.normal_to_height(np.zeros((1, 8, 3), np.uint8), edge="mirror")
    with pytest.raises(ValueError, match="too small for filter='sobel5'"):
        hn.normal_to_height(np.zeros((4, 8, 3), np.uint8), edge="clamp", filter="sobel5")
    with pytest.raises(ValueError, match="float_encoding"):
        hn.normal_to_height(n.astype(np.float32), float_encoding="srgb")


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("shape", [(2, 3), (5, 7), (33, 17), (40, 64)])
def test_divergence_kernel_is_the_adjoint_of_the_forward_filter(filt, shape):
    """slopes.cl's divergence (interior and wrap borders) equals -(Dx p + Dy q) of the float64
    sparse forward operators, i.e. Dx^T p + Dy^T q."""
    from heightnorm.maps import integrate
    rng = np.random.default_rng(3)
    n = rng.normal(size=shape + (3,)) * [0.3, 0.3, 0.1] + [0, 0, 1]
    n = (n / np.linalg.norm(n, axis=2, keepdims=True)).astype(np.float32)
    normals, decode = integrate._decode_arguments(n, 3.0, "opengl", False, False, "unit")
    p, q = integrate._slopes(normals, decode, None)
    div = integrate._divergence(normals, decode, filt, "wrap", None)
    dx_p = forward_slopes(p, filter=filt, edge="wrap")[0]
    dy_q = forward_slopes(q, filter=filt, edge="wrap")[1]
    expected = -(dx_p + dy_q)
    scale = np.abs(p).max() + np.abs(q).max()
    np.testing.assert_allclose(div, expected, rtol=0, atol=2e-6 * scale)


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("shape", [(3, 9), (9, 3), (3, 3), (4, 9), (5, 5), (6, 17)])
def test_divergence_route_on_small_maps(filt, edge, shape):
    """The border kernel's extensions at sizes where a 5x5 filter's reflections reach the far
    side (mirror: i = -2 is the last sample of 3, where the odd extension is 0)."""
    from heightnorm.maps import integrate
    if edge == "clamp" and hn.FILTERS[filt] > 1:
        return  # conjugate gradients (and too small for them below 5 pixels)
    h = modes_height(shape, edge, seed=2, kmax=2)
    n = hn.normal_map(h.astype(np.float32), filter=filt, strength=4.0, edge=edge)
    got = hn.normal_to_height(n, filter=filt, strength=4.0, edge=edge)
    p, q = integrate.slopes_from_normals(n, strength=4.0)
    slopes_route = integrate._solve_fast(p, q, filt, edge, integrate.QUANTISED_REGULARIZATION[
        n.dtype])
    slopes_route -= slopes_route.mean(dtype=np.float64)
    np.testing.assert_allclose(got, slopes_route, rtol=0,
                               atol=1e-5 * max(np.abs(slopes_route).max(), 1e-3))


@pytest.mark.parametrize("filt", FILTERS)
@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("edge", EDGES)
def test_quantised_divergence_route_equals_slopes_route(filt, bits, edge):
    """Quantised maps take the route from the divergence (one transform and its inverse); it
    gives the slopes' route's result (three transforms). Float maps keep that one: without
    regularization the divergence's rounding would be amplified near Nyquist. clamp with 5x5
    filters is solved by conjugate gradients either way."""
    from heightnorm.maps import integrate
    shape = (48, 40)
    h = modes_height(shape, edge, seed=5)
    n = hn.normal_map(h.astype(np.float32), filter=filt, bits=bits, strength=4.0, edge=edge)
    lam = integrate.QUANTISED_REGULARIZATION[n.dtype]
    grid = integrate._EDGE_GRIDS[edge]
    assert integrate._divergence_is_stable(grid, shape, filt, lam)
    assert not integrate._divergence_is_stable(grid, shape, "sobel3", 0.0)
    got = hn.normal_to_height(n, filter=filt, strength=4.0, edge=edge)
    if edge == "clamp" and hn.FILTERS[filt] > 1:
        return
    p, q = integrate.slopes_from_normals(n, strength=4.0)
    slopes_route = integrate._solve_fast(p, q, filt, edge, lam)
    slopes_route -= slopes_route.mean(dtype=np.float64)
    np.testing.assert_allclose(got, slopes_route, rtol=0,
                               atol=2e-5 * np.abs(slopes_route).max())
