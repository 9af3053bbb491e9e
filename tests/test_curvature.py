"""curvature, convexity and concavity against analytic surfaces and a float64 reference."""

import numpy as np
import pytest
from scipy import ndimage

import heightnorm


def sphere_cap(size: int, radius: float, sign: float = 1.0) -> np.ndarray:
    """Heights (pixels) of a sphere of ``radius`` pixels, centred, on a flat base."""
    y, x = np.mgrid[:size, :size] - size // 2
    r2 = x * x + y * y
    return sign * np.sqrt(np.maximum(radius * radius - r2, 0.0))


def reference_mean_curvature(z: np.ndarray) -> np.ndarray:
    """float64 H = -div(grad z / sqrt(1 + |grad z|^2)) / 2 by the closed form (wrap edges)."""
    zx = (np.roll(z, -1, 1) - np.roll(z, 1, 1)) / 2
    zy = (np.roll(z, -1, 0) - np.roll(z, 1, 0)) / 2
    zxx = np.roll(z, -1, 1) - 2 * z + np.roll(z, 1, 1)
    zyy = np.roll(z, -1, 0) - 2 * z + np.roll(z, 1, 0)
    zxy = (np.roll(np.roll(z, -1, 0), -1, 1) - np.roll(np.roll(z, 1, 0), -1, 1)
           - np.roll(np.roll(z, -1, 0), 1, 1) + np.roll(np.roll(z, 1, 0), 1, 1)) / 4
    g2 = 1 + zx**2 + zy**2
    return -((1 + zy**2) * zxx - 2 * zx * zy * zxy + (1 + zx**2) * zyy) / (2 * g2**1.5)


@pytest.mark.parametrize("radius", [12.0, 40.0])
def test_sphere_cap_top_reads_one_over_r(radius):
    z = sphere_cap(96, radius)
    strength = 8.0
    k = heightnorm.curvature((z / strength).astype(np.float32), strength=strength)
    assert k.dtype == np.float32 and k.shape == z.shape
    assert k[48, 48] == pytest.approx(1 / radius, rel=0.01)


def test_dent_is_negative_and_bump_positive():
    bump = heightnorm.curvature(sphere_cap(64, 20.0).astype(np.float32), strength=1.0)
    dent = heightnorm.curvature(sphere_cap(64, 20.0, -1).astype(np.float32), strength=1.0)
    assert bump[32, 32] > 0 > dent[32, 32]
    assert dent[32, 32] == pytest.approx(-bump[32, 32], rel=1e-5)


def test_off_centre_points_of_the_sphere():
    """Mean curvature of a sphere is 1/R everywhere on it, also where it is steep."""
    radius = 30.0
    z = sphere_cap(96, radius)
    k = heightnorm.curvature(z.astype(np.float32), strength=1.0)
    y, x = np.mgrid[:96, :96] - 48
    inside = np.hypot(x, y) < 0.6 * radius  # slopes up to 0.75
    np.testing.assert_allclose(k[inside], 1 / radius, rtol=0.01)


def test_plane_is_zero():
    y, x = np.mgrid[:32, :48]
    plane = (0.01 * x - 0.02 * y).astype(np.float32)
    k = heightnorm.curvature(plane, strength=8.0, edge="clamp")
    assert np.abs(k[1:-1, 1:-1]).max() < 1e-5


def test_matches_float64_reference_and_sigma():
    rng = np.random.default_rng(2)
    h = ndimage.gaussian_filter(rng.random((64, 80)), 2.0, mode="wrap")
    strength = 20.0
    k = heightnorm.curvature(h.astype(np.float32), strength=strength)
    np.testing.assert_allclose(k, reference_mean_curvature(strength * h), atol=2e-5, rtol=1e-4)
    blurred = heightnorm.curvature(h.astype(np.float32), strength=strength, sigma=3.0)
    expected = reference_mean_curvature(strength * ndimage.gaussian_filter(h, 3.0, mode="wrap"))
    np.testing.assert_allclose(blurred, expected, atol=2e-5, rtol=1e-3)
    assert np.abs(blurred).max() < np.abs(k).max()  # broad scale: gentler curvature


def test_convexity_and_concavity_split_the_sign():
    rng = np.random.default_rng(4)
    h = ndimage.gaussian_filter(rng.random((48, 48)), 1.5, mode="wrap").astype(np.float32)
    k = heightnorm.curvature(h, strength=10.0, sigma=1.0)
    vex = heightnorm.convexity(h, strength=10.0, sigma=1.0)
    cave = heightnorm.concavity(h, strength=10.0, sigma=1.0)
    assert vex.dtype == cave.dtype == np.float32
    assert (vex >= 0).all() and (cave >= 0).all()
    np.testing.assert_array_equal(vex - cave, k)
    assert ((vex == 0) | (cave == 0)).all()


@pytest.mark.parametrize("kwargs, message", [
    (dict(sigma=-1.0), "sigma"), (dict(sigma=float("inf")), "sigma"),
    (dict(edge="tile"), "edge"), (dict(strength=None), "strength"),
])
def test_bad_options_name_the_argument(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        heightnorm.curvature(np.zeros((8, 8), np.float32), **kwargs)
