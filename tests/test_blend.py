"""blend_normals on the device against float64 formulas and their geometric meaning."""

import numpy as np
import pytest

import heightnorm as hn

METHODS = hn.BLEND_METHODS


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_normals(shape, seed, spread=0.5):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=shape + (3,)) * (spread, spread, 0.0) + (0, 0, 1)
    return unit(v).astype(np.float32)


def reference(method, b, d):
    b, d = unit(b), unit(d)
    if method == "linear":
        return unit(b + d)
    if method == "udn":
        return unit(np.dstack([b[..., 0] + d[..., 0], b[..., 1] + d[..., 1], b[..., 2]]))
    if method == "whiteout":
        return unit(np.dstack([b[..., 0] + d[..., 0], b[..., 1] + d[..., 1],
                               b[..., 2] * d[..., 2]]))
    if method == "pd":
        return unit(np.dstack([b[..., :2] * d[..., 2:] + d[..., :2] * b[..., 2:],
                               b[..., 2] * d[..., 2]]))
    return rotate_to(b, d)


def rotate_to(b, d):
    """The rotation taking (0, 0, 1) to b (Rodrigues, about z x b), applied to d; float64."""
    out = np.empty_like(d)
    for idx in np.ndindex(b.shape[:2]):
        n = b[idx]
        axis = np.cross([0.0, 0.0, 1.0], n)
        s, c = np.linalg.norm(axis), n[2]
        if s < 1e-15:
            out[idx] = d[idx]
            continue
        k = axis / s
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + s * kx + (1 - c) * kx @ kx
        out[idx] = rot @ d[idx]
    return out


@pytest.mark.parametrize("method", METHODS)
def test_float_matches_the_formula_and_is_unit(method):
    b, d = random_normals((16, 24), 1), random_normals((16, 24), 2)
    got = hn.blend_normals(b, d, method=method)
    assert got.dtype == np.float32 and got.shape == b.shape
    np.testing.assert_allclose(got, reference(method, b, d), atol=2e-6)
    np.testing.assert_allclose(np.linalg.norm(got, axis=2), 1.0, atol=1e-6)


def test_rnm_is_the_rotation_of_the_detail():
    b, d = random_normals((12, 12), 3, 0.8), random_normals((12, 12), 4, 0.8)
    got = hn.blend_normals(b, d, method="rnm")
    np.testing.assert_allclose(got, rotate_to(unit(b), unit(d)), atol=2e-6)


def test_pd_of_two_heights_is_the_normals_of_their_sum():
    rng = np.random.default_rng(5)
    y, x = np.mgrid[0:64, 0:64] * (2 * np.pi / 64)
    h1 = (0.3 * np.sin(x) * np.cos(y)).astype(np.float32)
    h2 = (0.02 * rng.standard_normal((64, 64))).astype(np.float32)
    got = hn.blend_normals(hn.height_to_normal(h1), hn.height_to_normal(h2), method="pd")
    np.testing.assert_allclose(got, hn.height_to_normal(h1 + h2), atol=2e-6)


@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("method", [m for m in METHODS if m != "linear"])
def test_flat_detail_returns_the_base(method, bits):
    base = hn.pack_normals(random_normals((16, 16), 6), bits=bits)
    flat = hn.pack_normals(np.broadcast_to(np.float32([0, 0, 1]), (16, 16, 3)).copy(),
                           bits=bits)
    got = hn.blend_normals(base, flat, method=method)
    assert got.dtype == base.dtype
    assert np.abs(got.astype(np.int64) - base).max() <= 1
    # and a flat base returns the detail for the methods that treat both alike
    if method in ("rnm", "whiteout", "pd"):
        back = hn.blend_normals(flat, base, method=method)
        assert np.abs(back.astype(np.int64) - base).max() <= 1


def test_linear_halves_the_detail():
    b = random_normals((4, 4), 7)
    flat = np.broadcast_to(np.float32([0, 0, 1]), b.shape).copy()
    np.testing.assert_allclose(hn.blend_normals(b, flat, method="linear"),
                               unit(b + flat), atol=2e-6)


def test_detail_strength_scales_the_detail_slopes():
    b, d = random_normals((8, 8), 8), random_normals((8, 8), 9)
    np.testing.assert_allclose(hn.blend_normals(b, d, detail_strength=0.0), b, atol=2e-6)
    dd = unit(d * np.float32([2, 2, 1]))
    np.testing.assert_allclose(hn.blend_normals(b, d, detail_strength=2.0),
                               reference("rnm", b, dd), atol=2e-6)


def test_kinds_packed_float_two_channel():
    b, d = random_normals((8, 8), 10), random_normals((8, 8), 11)
    want = hn.blend_normals(b, d, method="whiteout")
    packed = hn.blend_normals(hn.pack_normals(b, bits=32), hn.pack_normals(d, bits=32),
                              method="whiteout", float_encoding="packed")
    np.testing.assert_allclose(packed, hn.pack_normals(want, bits=32), atol=2e-6)
    p16 = hn.blend_normals(hn.pack_normals(b, bits=16), hn.pack_normals(d, bits=16)[..., :2],
                           method="whiteout")
    assert p16.dtype == np.uint16 and p16.shape == (8, 8, 3)
    np.testing.assert_allclose(hn.unpack_normals(p16), want, atol=1e-4)


def test_errors():
    a = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(ValueError, match="method"):
        hn.blend_normals(a, a, method="overlay")
    with pytest.raises(ValueError, match="same height and width"):
        hn.blend_normals(a, np.zeros((4, 5, 3), np.uint8))
    with pytest.raises(ValueError, match="detail_strength"):
        hn.blend_normals(a, a, detail_strength=float("nan"))
    with pytest.raises(TypeError, match="detail"):
        hn.blend_normals(a, np.zeros((4, 4, 3), np.int16))
