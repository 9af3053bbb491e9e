"""ambient_occlusion and cavity against analytic values and a float64 Monte Carlo ray marcher."""

import math

import numpy as np
import pytest

import heightnorm
import heightnorm.maps.ao as ao_module
from heightnorm.maps.ao import sweep_directions


def fourier_surface(size: int, amplitude: float, seed: int = 0) -> np.ndarray:
    """A smooth periodic surface (float64 heights in pixels) of a few low frequencies."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[:size, :size] * (2 * np.pi / size)
    z = np.zeros((size, size))
    for _ in range(6):
        fx, fy = rng.integers(-3, 4, size=2)
        z += rng.normal() * np.cos(fx * x + fy * y + rng.uniform(0, 2 * np.pi))
    return amplitude * z / np.abs(z).max()


def bilinear_wrap(z: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    rows, cols = z.shape
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    x0 = x0.astype(np.int64) % cols
    y0 = y0.astype(np.int64) % rows
    x1, y1 = (x0 + 1) % cols, (y0 + 1) % rows
    top = z[y0, x0] * (1 - fx) + z[y0, x1] * fx
    bottom = z[y1, x0] * (1 - fx) + z[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def monte_carlo_ao(z: np.ndarray, radius: float, rays_per_side: int = 24,
                   step: float = 0.5, seed: int = 1) -> np.ndarray:
    """float64 reference: stratified cosine-weighted rays about the central-difference normal,
    marched over the bilinear height field (wrap) out to ``radius`` pixels horizontally."""
    rows, cols = z.shape
    gx = (np.roll(z, -1, 1) - np.roll(z, 1, 1)) / 2
    gy = (np.roll(z, -1, 0) - np.roll(z, 1, 0)) / 2
    n = np.stack([-gx, -gy, np.ones_like(z)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    helper = np.where(np.abs(n[..., :1]) < 0.9, [1.0, 0, 0], [0, 1.0, 0])
    t = np.cross(helper, n)
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    b = np.cross(n, t)
    rng = np.random.default_rng(seed)
    k = rays_per_side
    u1 = (np.arange(k)[:, None] + rng.random((k, k))) / k
    u2 = (np.arange(k)[None, :] + rng.random((k, k))) / k
    r, phi = np.sqrt(u1).ravel(), 2 * np.pi * u2.ravel()
    local = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - r * r)], -1)  # (M, 3)
    w = (local[None, None, :, 0, None] * t[:, :, None] + local[None, None, :, 1, None]
         * b[:, :, None] + local[None, None, :, 2, None] * n[:, :, None])  # (H, W, M, 3)
    horizontal = np.hypot(w[..., 0], w[..., 1])
    safe = np.maximum(horizontal, 1e-12)
    ux, uy, tan_elev = w[..., 0] / safe, w[..., 1] / safe, w[..., 2] / safe
    py, px = np.mgrid[:rows, :cols].astype(np.float64)
    blocked = np.zeros(w.shape[:3], bool)
    for d in np.arange(step, radius + 1e-9, step):
        surface = bilinear_wrap(z, px[..., None] + d * ux, py[..., None] + d * uy)
        blocked |= surface > z[..., None] + d * tan_elev
    return 1.0 - blocked.mean(axis=-1)


def test_flat_is_exactly_one():
    for edge in ("wrap", "clamp", "mirror"):
        ao = heightnorm.ambient_occlusion(np.full((37, 53), 0.3, np.float32), edge=edge)
        assert ao.dtype == np.float32 and ao.shape == (37, 53)
        assert (ao == 1.0).all()


def test_tilted_plane_is_unoccluded():
    """Away from the borders (where the clamped heights turn the plane flat, which does
    occlude the downhill side) a plane is open."""
    ramp = np.tile(np.arange(64, dtype=np.float32) * 0.05, (48, 1))
    ao = heightnorm.ambient_occlusion(ramp, strength=8, edge="clamp", radius=8, directions=32)
    assert np.abs(ao[10:-10, 10:-10] - 1).max() < 2e-3
    assert ao[24, 2] < 0.99  # the flat floor beyond the left border rises above the plane


@pytest.mark.parametrize("radius_px, depth_px", [(20, 10), (16, 24)])
def test_cylindrical_pit_centre(radius_px, depth_px):
    n = 96
    y, x = np.mgrid[:n, :n] - n // 2
    strength = 4.0
    h = np.where(np.hypot(x, y) < radius_px, -depth_px / strength, 0.0).astype(np.float32)
    ao = heightnorm.ambient_occlusion(h, strength=strength, radius=48, directions=32)
    expected = radius_px**2 / (radius_px**2 + depth_px**2)
    # The rim is sampled at whole-pixel steps just beyond R: the horizon distance is R..R+1.
    low = radius_px**2 / (radius_px**2 + depth_px**2)
    high = (radius_px + 1) ** 2 / ((radius_px + 1) ** 2 + depth_px**2)
    assert low - 1e-3 <= ao[n // 2, n // 2] <= high + 1e-3
    assert abs(ao[n // 2, n // 2] - expected) < 0.03
    # Outside the pit on the flat rim plateau far from it: unoccluded.
    assert ao[2, 2] == pytest.approx(1.0, abs=1e-6)


def test_radius_limits_the_pit_wall():
    """A pit wider than the radius: its centre sees no wall at all."""
    n = 96
    y, x = np.mgrid[:n, :n] - n // 2
    h = np.where(np.hypot(x, y) < 30, -1.0, 0.0).astype(np.float32)
    ao = heightnorm.ambient_occlusion(h, strength=8, radius=20)
    assert ao[n // 2, n // 2] == 1.0


def test_matches_monte_carlo_reference():
    z = fourier_surface(32, amplitude=5.0)
    strength = 2.0
    radius = 10.0
    reference = monte_carlo_ao(z, radius)
    errors = []
    for directions in (4, 16, 64):
        ao = heightnorm.ambient_occlusion((z / strength).astype(np.float32), strength=strength,
                                          radius=radius, directions=directions)
        errors.append(np.abs(ao - reference).mean())
    assert errors[1] < 0.015 and errors[2] < 0.015, errors  # issue: 0.02; measured 0.009
    assert errors[2] <= errors[0], errors
    assert reference.min() < 0.8  # the surface really occludes


def test_strength_scales_relief_and_sign():
    z = fourier_surface(32, amplitude=1.0, seed=3).astype(np.float32)
    a = heightnorm.ambient_occlusion(z, strength=4.0, radius=10)
    b = heightnorm.ambient_occlusion(z * 2, strength=2.0, radius=10)
    np.testing.assert_allclose(a, b, atol=2e-5)
    inverted = heightnorm.ambient_occlusion(-z, strength=4.0, radius=10)
    np.testing.assert_allclose(heightnorm.ambient_occlusion(z, strength=-4.0, radius=10),
                               inverted, atol=2e-5)


def test_wrap_sees_across_the_border():
    """A wall just across the left border shades the first columns only with wrap."""
    h = np.zeros((32, 64), np.float32)
    h[:, 56:] = 1.0
    wrap = heightnorm.ambient_occlusion(h, strength=8, radius=16, edge="wrap")
    clamp = heightnorm.ambient_occlusion(h, strength=8, radius=16, edge="clamp")
    assert wrap[16, 2] < 0.9 and clamp[16, 2] == 1.0


def test_cavity_is_short_radius_ao():
    z = fourier_surface(48, amplitude=8.0, seed=5).astype(np.float32)
    np.testing.assert_array_equal(
        heightnorm.cavity(z, strength=1.0),
        heightnorm.ambient_occlusion(z, strength=1.0, radius=4.0))
    assert (heightnorm.cavity(z, strength=1.0) >= heightnorm.ambient_occlusion(
        z, strength=1.0, radius=24.0) - 1e-6).all()


def test_directions_are_evenly_spaced():
    dirs = sweep_directions(8)
    assert dirs[0] == (1.0, 0.0) and dirs[2] == (0.0, 1.0)
    assert all(math.isclose(math.hypot(*d), 1.0) for d in dirs)


@pytest.mark.parametrize("kwargs, message", [
    (dict(radius=0.5), "radius"), (dict(radius=float("nan")), "radius"),
    (dict(directions=0), "directions"), (dict(directions=2.5), "directions"),
    (dict(edge="repeat"), "edge"), (dict(strength="8"), "strength"),
])
def test_bad_options_name_the_argument(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        heightnorm.ambient_occlusion(np.zeros((8, 8), np.float32), **kwargs)


def test_bad_heights():
    with pytest.raises(TypeError, match="height"):
        heightnorm.ambient_occlusion(np.zeros((8, 8), np.uint8))
    bad = np.zeros((8, 8), np.float32)
    bad[3, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        heightnorm.ambient_occlusion(bad)


def line_sweep_reference(h, scale, radius, direction, edge):
    """AO of one direction (weight 2) from :func:`line_sweep_occlusion`."""
    return ao_from_occlusion(h, scale, line_sweep_occlusion(h, scale, radius, direction, edge),
                             2.0, edge)


def line_sweep_occlusion(h, scale, radius, direction, edge):
    """The kernel's sampling with brute-force horizons (float64): lines along ``direction``
    one pixel apart, through whole minor positions at the middle major index, heights
    interpolated across them, the highest slope over every sample within the radius, each
    sample's occlusion split between its two pixels."""
    rows, cols = h.shape
    ux, uy = direction
    x_major = abs(ux) >= abs(uy)
    major, minor = (ux, uy) if x_major else (uy, ux)
    na, nb = (cols, rows) if x_major else (rows, cols)
    step = np.float32(minor / abs(major))
    length = 1 / abs(major)
    steps = max(1, int(math.floor(radius / length + 1e-9)))
    sign = 1 if major > 0 else -1
    first = 0 if sign > 0 else na - 1
    middle = (na - 1) // 2
    anchor = -float(step) * (middle if sign > 0 else na - 1 - middle)
    phase = float(np.float32(anchor - math.floor(anchor)))

    def index(i, n):
        return i % n if edge == "wrap" else min(max(i, 0), n - 1)

    def height(k, line):
        b = line + phase + float(step) * k
        b0 = math.floor(b)
        a = index(first + sign * k, na)
        z0, z1 = ((h[index(b0, nb), a], h[index(b0 + 1, nb), a]) if x_major
                  else (h[a, index(b0, nb)], h[a, index(b0 + 1, nb)]))
        return scale * (z0 + (b - b0) * (z1 - z0)), b0, b - b0

    acc = np.zeros((rows, cols))
    reach = int(abs(step) * na) + 2
    for line in range(-nb - reach, nb + reach):
        for k in range(na):
            z, b0, f = height(k, line)
            if b0 + 1 < 0 or b0 >= nb:
                continue
            g = (height(k - 1, line)[0] - height(k + 1, line)[0]) / (2 * length)
            s = max([g] + [(height(k - j, line)[0] - z) / (j * length)
                           for j in range(1, steps + 1)])
            q = 1 / (1 + s * s)
            occ = 0.5 * s * s * q + 0.25 * g * (math.pi - 2 * math.atan(s) - 2 * s * q)
            a = first + sign * k
            for row, w in ((b0, 1 - f), (b0 + 1, f)):
                if 0 <= row < nb:
                    acc[(row, a) if x_major else (a, row)] += occ * w
    return acc


def ao_from_occlusion(h, scale, acc, weight, edge):
    rows, cols = h.shape
    z = scale * h.astype(np.float64)
    e = np.arange(cols)
    r = np.arange(rows)
    if edge == "wrap":
        zx = (np.roll(z, -1, 1) - np.roll(z, 1, 1)) / 2
        zy = (np.roll(z, -1, 0) - np.roll(z, 1, 0)) / 2
    else:
        zx = (z[:, np.minimum(e + 1, cols - 1)] - z[:, np.maximum(e - 1, 0)]) / 2
        zy = (z[np.minimum(r + 1, rows - 1)] - z[np.maximum(r - 1, 0)]) / 2
    return np.clip((1 - weight * acc) / np.sqrt(1 + zx**2 + zy**2), 0, 1)


@pytest.mark.parametrize("edge", ["wrap", "clamp"])
@pytest.mark.parametrize("angle", [0.0, 30.0, 45.0, 110.0, 225.0])
def test_equals_brute_force_line_sweep(monkeypatch, edge, angle):
    z = fourier_surface(20, amplitude=1.0, seed=7)[:, :18].astype(np.float32)
    direction = (math.cos(math.radians(angle)), math.sin(math.radians(angle)))
    monkeypatch.setattr(ao_module, "sweep_directions", lambda n: [direction])
    got = heightnorm.ambient_occlusion(z, strength=6.0, radius=8, directions=1, edge=edge)
    want = line_sweep_reference(z, 6.0, 8, direction, edge)
    np.testing.assert_allclose(got, want, atol=2e-5)


@pytest.mark.parametrize("edge", ["wrap", "clamp"])
@pytest.mark.parametrize("angle", [0.0, 30.0, 45.0, 110.0, 200.0])
def test_paired_sweep_equals_both_brute_force_sweeps(monkeypatch, edge, angle):
    """An even number of directions sweeps each opposite pair once (the horizons ahead of
    each sample on the same lines): the float64 sweeps of both directions, each on its own."""
    z = fourier_surface(20, amplitude=1.0, seed=5)[:17, :].astype(np.float32)
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    pair = [(c, s), (-c, -s)]
    monkeypatch.setattr(ao_module, "sweep_directions", lambda n: pair)
    monkeypatch.setattr(ao_module, "pairs_opposite_directions", lambda n, *rest: n % 2 == 0)
    got = heightnorm.ambient_occlusion(z, strength=6.0, radius=6, directions=2, edge=edge)
    acc = sum(line_sweep_occlusion(z, 6.0, 6, d, edge) for d in pair)
    np.testing.assert_allclose(got, ao_from_occlusion(z, 6.0, acc, 1.0, edge), atol=2e-5)
    assert got.min() < 0.95


def test_pairing_follows_the_radius():
    """Opposite directions share a sweep for even counts and radii up to a quarter of the
    shorter side; both ways sample the same lines, so the choice changes nothing but time."""
    assert ao_module.pairs_opposite_directions(16, 64.0, 4096, 4096)
    assert ao_module.pairs_opposite_directions(16, 64.0, 256, 300)
    assert not ao_module.pairs_opposite_directions(16, 64.1, 256, 300)
    assert not ao_module.pairs_opposite_directions(15, 1.0, 4096, 4096)
    assert ao_module.sweep_count(16, True) == 8 and ao_module.sweep_count(16, False) == 16


@pytest.mark.parametrize("pairing", [True, False])
@pytest.mark.parametrize("edge", ["wrap", "clamp", "mirror"])
def test_transposed_image_gives_transposed_ao(monkeypatch, edge, pairing):
    """Directions near the columns sweep a transposed copy; the direction set is symmetric
    under transposition (16 directions), so AO(h.T) = AO(h).T up to rounding."""
    monkeypatch.setattr(ao_module, "pairs_opposite_directions",
                        lambda n, *rest: pairing and n % 2 == 0)
    z = fourier_surface(48, amplitude=1.0, seed=7)[:40, :].astype(np.float32)  # not square
    a = heightnorm.ambient_occlusion(z, strength=6.0, radius=12, edge=edge)
    b = heightnorm.ambient_occlusion(np.ascontiguousarray(z.T), strength=6.0, radius=12,
                                     edge=edge)
    np.testing.assert_allclose(b, a.T, atol=1e-5)
    assert a.min() < 0.9


@pytest.mark.parametrize("edge, directions, radius", [
    ("wrap", 16, 30.0), ("clamp", 7, 30.0), ("mirror", 16, 12.5), ("wrap", 5, 300.0),
    ("clamp", 8, 200.0), ("wrap", 12, 50.0),
])
@pytest.mark.parametrize("pairing", [True, False])
def test_equals_the_hull_kernel(monkeypatch, pairing, edge, directions, radius):
    """The SIMD brute-force sweep (every sample of each window, 8 lines per vector) and the
    previous kernel (exact horizons from block/undo convex hulls, one line per work-item) are
    independent searches for the same maximum over the same samples."""
    from heightnorm.maps.ao_hull import ambient_occlusion_hull

    # Paired sweeps (one per opposite pair) are used for radii up to a quarter of the shorter
    # side; here both ways are forced at every radius.
    monkeypatch.setattr(ao_module, "pairs_opposite_directions",
                        lambda n, *rest: pairing and n % 2 == 0)
    rng = np.random.default_rng(11)
    z = (fourier_surface(96, amplitude=1.0, seed=2)[:72, :90]
         + 0.05 * rng.standard_normal((72, 90))).astype(np.float32)  # not square, rough
    options = {"strength": 12.0, "radius": radius, "directions": directions, "edge": edge}
    got = heightnorm.ambient_occlusion(z, **options)
    want = ambient_occlusion_hull(z, **options)
    np.testing.assert_allclose(got, want, atol=2e-5)
    assert got.min() < 0.8


@pytest.mark.filterwarnings("ignore::pyopencl.CompilerWarning")  # float16 ABI note on AVX2
@pytest.mark.parametrize("lanes", [4, 16])
def test_other_vector_widths(monkeypatch, lanes):
    """The 16-lane build (AVX-512 devices) and the 4-lane one give the 8-lane result, paired
    sweeps included."""
    monkeypatch.setattr(ao_module, "pairs_opposite_directions", lambda n, *rest: n % 2 == 0)
    z = fourier_surface(64, amplitude=1.0, seed=4)[:50, :].astype(np.float32)
    options = {"strength": 10.0, "radius": 20.0, "directions": 12, "edge": "clamp"}
    want = heightnorm.ambient_occlusion(z, **options)
    monkeypatch.setattr(ao_module, "sweep_lanes", lambda device: lanes)
    got = heightnorm.ambient_occlusion(z, **options)
    np.testing.assert_allclose(got, want, atol=2e-6)
    assert want.min() < 0.9
