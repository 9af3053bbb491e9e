"""The lighting preview: meshes and tangents, the kernel against float64 references, the lighting
conventions (light direction, OpenGL/DirectX), the API's options and errors, and the CLI."""

import doctest
import os
import shutil

import numpy as np
import OpenImageIO as oiio
import preview_reference as ref
import pytest

import heightnorm as hn
from heightnorm.cl.runtime import get_runtime
from heightnorm.cli import main
from heightnorm.mesh import primitives as hm
from heightnorm.preview import render as pv

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "gravel.png")


@pytest.fixture(scope="module")
def gravel():
    image = hn.read_image(SAMPLE)
    return image, hn.normal_map(image)


def render_mesh(mesh, normal_map, *, albedo=None, float_encoding="unit", **options):
    """render_preview with a custom mesh (a coarse sphere, say) through the internal scene."""
    settings, normal, tex, _ = pv._prepare(normal_map, albedo, True, float_encoding, options)
    scene = pv._Scene(get_runtime(), settings, normal, tex, True, mesh)
    return scene.render([settings.light], compare=False)[0]


def assert_close(got, want, hit=None, *, tolerance=1, silhouette=0):
    """Within ``tolerance`` levels per channel; ``silhouette`` pixels may differ entirely."""
    assert got.shape == want.shape and got.dtype == np.uint8
    diff = np.abs(got.astype(int) - want.astype(int)).max(axis=2)
    bad = diff > tolerance
    assert bad.sum() <= silhouette, (int(bad.sum()), np.argwhere(bad)[:10].tolist())
    if hit is not None:
        assert hit.any() and (~hit).any()


def dome(size=64, radius=0.45):
    """A raised spherical cap filling most of the map, centred on the pixel grid (symmetric
    left-right and top-bottom)."""
    c = (size - 1) / 2
    y, x = np.mgrid[0:size, 0:size]
    r2 = ((x - c) ** 2 + (y - c) ** 2) / (radius * size) ** 2
    return np.sqrt(np.clip(1 - r2, 0, None)).astype(np.float32)


# -- meshes and tangents --------------------------------------------------------------------------

def test_quad_mesh_tangents_exact():
    m = hm.quad_mesh()
    np.testing.assert_array_equal(m.tangents, np.tile([1, 0, 0, 1], (4, 1)))
    wide = hm.quad_mesh(aspect=2.0)
    assert np.abs(wide.positions).max(axis=0).tolist() == [1.0, 0.5, 0.0]


def test_sphere_tangents_unit_orthogonal_and_along_dp_du():
    m = hm.sphere_mesh()
    t, w = m.tangents[:, :3].astype(np.float64), m.tangents[:, 3]
    n = m.normals.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1, atol=1e-6)
    np.testing.assert_allclose(np.sum(t * n, axis=1), 0, atol=1e-6)
    assert np.all(w == 1)
    # dP/du of the parametrisation, away from the poles: d/dphi (sin t sin p, cos t, sin t cos p)
    rings, segments = m.rings, m.segments
    i, j = np.divmod(np.arange(len(t)), segments + 1)
    phi = 2 * np.pi * j / segments - np.pi
    east = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=1)
    angle = np.degrees(np.arccos(np.clip(np.sum(t * east, axis=1), -1, 1)))
    body = (i > 0) & (i < rings)
    # Per-triangle dP/du of a split trapezoid is tilted by up to half a cell toward the poles
    # (a first-order discretisation error: it halves when the mesh is refined); exact at the
    # equator, where the cells are symmetric.
    assert angle[body].max() < 0.55 * 180 / rings
    assert angle[i == rings // 2].max() < 0.05
    fine = hm.sphere_mesh(rings=2 * rings, segments=2 * segments)
    i2, j2 = np.divmod(np.arange(len(fine.tangents)), 2 * segments + 1)
    phi2 = np.pi * j2 / segments - np.pi
    east2 = np.stack([np.cos(phi2), np.zeros_like(phi2), -np.sin(phi2)], axis=1)
    angle2 = np.degrees(np.arccos(np.clip(np.sum(fine.tangents[:, :3] * east2, axis=1), -1, 1)))
    assert angle2[(i2 > 0) & (i2 < 2 * rings)].max() < 0.55 * angle[body].max()
    # The mesh itself: vertices on the unit sphere, outward counter-clockwise triangles.
    np.testing.assert_allclose(np.linalg.norm(m.positions, axis=1), 1, atol=1e-6)
    p = m.positions.astype(np.float64)[m.triangles]
    outward = np.sum(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]) * p.mean(axis=1), axis=1)
    assert np.all(outward > 0)
    assert m.triangles.shape[0] == 2 * segments * (rings - 1)


def test_sphere_triangle_order_matches_the_kernels_index():
    m = hm.sphere_mesh(rings=5, segments=7)
    stride = m.segments + 1
    for r in range(m.rings):
        for s in range(m.segments):
            first = m.triangles[hm.sphere_triangle_index(r, s, 0, m.rings, m.segments)]
            assert first[0] == r * stride + s  # every cell's triangles start at its corner


def test_compute_tangents_affine_uvs_on_a_tilted_plane():
    # A tilted planar grid with a sheared affine UV map: dP/du is the same everywhere.
    a, b = np.array([1.0, 0.3, 0.2]), np.array([-0.2, 1.0, 0.5])
    gy, gx = np.mgrid[0:4, 0:5].reshape(2, -1)
    p = gx[:, None] * a + gy[:, None] * b
    m = np.array([[0.7, 0.25], [-0.15, 0.4]])  # (u, v) = m @ (gx, gy)
    uv = (m @ np.stack([gx, gy])).T
    quads = [(r * 5 + c, r * 5 + c + 1, (r + 1) * 5 + c + 1, (r + 1) * 5 + c)
             for r in range(3) for c in range(4)]
    tris = np.array([t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))])
    n = np.tile(np.cross(a, b) / np.linalg.norm(np.cross(a, b)), (len(p), 1))
    tan = hn.compute_tangents(p.astype(np.float32), n, uv.astype(np.float32), tris)
    dp_duv = np.stack([a, b], axis=1) @ np.linalg.inv(m)  # columns dP/du, dP/dv
    want = dp_duv[:, 0] / np.linalg.norm(dp_duv[:, 0])
    np.testing.assert_allclose(tan[:, :3], np.tile(want, (len(p), 1)), atol=2e-6)
    assert np.all(tan[:, 3] == 1)
    mirrored = uv * [-1, 1]
    tan = hn.compute_tangents(p.astype(np.float32), n, mirrored.astype(np.float32), tris)
    np.testing.assert_allclose(tan[:, :3], np.tile(-want, (len(p), 1)), atol=2e-6)
    assert np.all(tan[:, 3] == -1)


def test_compute_tangents_mirrored_sphere_half():
    m = hm.sphere_mesh(rings=8, segments=16)
    uv = m.uvs.copy()
    uv[:, 0] = -uv[:, 0]  # mirrored texture
    tan = hn.compute_tangents(m.positions, m.normals, uv, m.triangles)
    used = np.unique(m.triangles)  # the grid's last pole vertices belong to no triangle
    assert len(used) == len(uv) - 2
    assert np.all(tan[used, 3] == -1)
    np.testing.assert_allclose(tan[used, :3], -m.tangents[used, :3], atol=1e-6)


def test_compute_tangents_validation():
    p = np.zeros((3, 3), np.float32)
    n = np.tile(np.float32([0, 0, 1]), (3, 1))
    uv = np.zeros((3, 2), np.float32)
    t = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match="positions"):
        hn.compute_tangents(p[:, :2], n, uv, t)
    with pytest.raises(TypeError, match="triangles"):
        hn.compute_tangents(p, n, uv, t.astype(np.float32))
    with pytest.raises(ValueError, match="index"):
        hn.compute_tangents(p, n, uv, t + 1)
    with pytest.raises(ValueError, match="zero"):
        hn.compute_tangents(p, np.zeros_like(n), uv, t)
    with pytest.raises(ValueError, match="same length"):
        hn.compute_tangents(p, n[:2], uv, t)
    # Degenerate UVs: any unit tangent perpendicular to the normal, w = +1.
    out = hn.compute_tangents(np.eye(3, dtype=np.float32), n, uv, t)
    np.testing.assert_allclose(np.linalg.norm(out[:, :3], axis=1), 1, atol=1e-6)
    np.testing.assert_allclose(out[:, :3] @ [0, 0, 1], 0, atol=1e-6)


# -- the kernel against float64 references --------------------------------------------------------

def test_quad_matches_numpy_shading_reference(gravel):
    image, packed = gravel
    for size, options in [((67, 53), {}),
                          ((40, 61), dict(light=(0.3, -0.8, 0.6), convention="directx",
                                          strength=2.5, ambient=0.3, specular=0.6,
                                          shininess=12.0)),
                          ((33, 33), dict(light=(0, 0, 1), strength=0.0))]:
        want, hit = ref.quad_shading(packed, albedo=image, size=size, **options)
        got = hn.render_preview(packed, albedo=image, size=size, **options)
        assert_close(got, want, hit)
        want, _ = ref.quad_shading(packed, size=size, **options)  # no albedo
        assert_close(hn.render_preview(packed, size=size, **options), want)


def test_quad_reference_with_float_and_16_bit_maps(rng):
    h = rng.random((24, 40)).astype(np.float32)
    unit = hn.height_to_normal(h, strength=3)
    want, hit = ref.quad_shading(unit, size=(48, 40))
    assert_close(hn.render_preview(unit, size=(48, 40)), want, hit)
    packed16 = hn.normal_map(h, bits=16, strength=3)
    assert_close(hn.render_preview(packed16, size=(48, 40)), want, hit)
    packed32 = hn.normal_map(h, bits=32, strength=3)
    got = hn.render_preview(packed32, size=(48, 40), float_encoding="packed")
    assert_close(got, want, hit)


@pytest.mark.parametrize("shape, options", [
    ("sphere", {}),
    ("sphere", dict(yaw=30, pitch=-20, roll=10, convention="directx", strength=2.0)),
    ("cube", dict(yaw=35, pitch=25)),
    ("cube", dict(yaw=-120, pitch=-40, roll=75, light=(1, -0.2, 0.3))),
    ("quad", dict(yaw=40, pitch=-30, roll=20)),
])
def test_meshes_match_brute_force_reference(gravel, shape, options):
    image, packed = gravel
    mesh = pv._mesh_for(shape, packed.shape[1] / packed.shape[0])
    want, hit = ref.render(mesh, packed, albedo=image, size=(58, 45), **options)
    got = hn.render_preview(packed, albedo=image, shape=shape, size=(58, 45), **options)
    assert_close(got, want, hit)


@pytest.mark.parametrize("rings, segments", [(3, 4), (6, 12), (8, 16)])
def test_coarse_spheres_hit_the_flat_triangles(gravel, rings, segments):
    # Coarse meshes are far from the sphere: the cell walk must find the exact triangle.
    image, packed = gravel
    mesh = hm.sphere_mesh(rings=rings, segments=segments)
    for options in (dict(yaw=17, pitch=33, roll=-12), dict(yaw=185, pitch=-80),
                    dict(yaw=3, pitch=2)):
        want, hit = ref.render(mesh, packed, albedo=image, size=(60, 44), **options)
        got = render_mesh(mesh, packed, albedo=image, size=(60, 44), **options)
        assert_close(got, want, hit)


# -- flat maps: the mesh's own shading ------------------------------------------------------------

@pytest.mark.parametrize("shape, options", [("quad", {}), ("sphere", dict(yaw=20, pitch=10)),
                                            ("cube", dict(yaw=30, pitch=20, roll=5))])
def test_flat_map_renders_exactly_like_the_mesh_normals(shape, options):
    albedo = np.random.default_rng(3).integers(0, 255, (16, 16, 3), dtype=np.uint8)
    own = hn.render_preview(None, albedo=albedo, shape=shape, size=(72, 56), **options)
    flat_unit = np.zeros((16, 16, 3), np.float32)
    flat_unit[..., 2] = 1
    flat_packed = np.full((9, 9, 3), 0.5, np.float32)  # square: the quad takes its aspect
    flat_packed[..., 2] = 1
    np.testing.assert_array_equal(
        hn.render_preview(flat_unit, albedo=albedo, shape=shape, size=(72, 56), **options), own)
    np.testing.assert_array_equal(
        hn.render_preview(flat_packed, albedo=albedo, shape=shape, size=(72, 56),
                          float_encoding="packed", **options), own)
    np.testing.assert_array_equal(
        hn.render_preview(flat_unit, albedo=albedo, shape=shape, size=(72, 56),
                          strength=5.0, convention="directx", **options), own)
    # ... and that is the shading of the interpolated vertex normals.
    mesh = pv._mesh_for(shape, 1.0)
    want, hit = ref.render(mesh, None, albedo=albedo, size=(72, 56), **options)
    assert_close(own, want, hit)
    # An 8-bit "flat" map (128, 128, 255) is tilted by 1/255: within a level or two.
    eight = np.full((4, 4, 3), (128, 128, 255), np.uint8)
    got = hn.render_preview(eight, albedo=albedo, shape=shape, size=(72, 56), **options)
    assert_close(got, own, tolerance=2)


# -- lighting conventions -------------------------------------------------------------------------

def brightness(img):
    return img.astype(np.float64).mean(axis=2)


def halves(img, hit):
    """Mean brightness of the left, right, upper and lower halves of the object."""
    h, w = hit.shape
    b = brightness(img)
    left = b[:, : w // 2][hit[:, : w // 2]].mean()
    right = b[:, w - w // 2:][hit[:, w - w // 2:]].mean()
    upper = b[: h // 2][hit[: h // 2]].mean()
    lower = b[h - h // 2:][hit[h - h // 2:]].mean()
    return left, right, upper, lower


@pytest.fixture(scope="module")
def domes():
    h = dome()
    options = dict(strength=20, edge="clamp")
    return (hn.normal_map(h, convention="opengl", **options),
            hn.normal_map(h, convention="directx", **options))


def quad_pixels(size):
    return hn.render_preview(None, size=size, background=(0, 0, 0)).any(axis=2)


def test_raised_dome_is_lit_from_the_light_side(domes):
    opengl, _ = domes
    hit = quad_pixels((64, 64))
    left, right, upper, lower = halves(
        hn.render_preview(opengl, light=(-1, 0, 0.5), size=(64, 64), specular=0.0), hit)
    assert left > right + 20 and abs(upper - lower) < 1
    left, right, upper, lower = halves(
        hn.render_preview(opengl, light=(0, 1, 0.5), size=(64, 64), specular=0.0), hit)
    assert upper > lower + 20 and abs(left - right) < 1
    # On the sphere too (the map's middle is the middle of the front hemisphere).
    hit = hn.render_preview(None, shape="sphere", size=(64, 64), background=(0, 0, 0))
    hit = hit.any(axis=2)
    flat = hn.render_preview(None, shape="sphere", size=(64, 64), light=(0, 1, 0.5),
                             specular=0.0)
    bumpy = hn.render_preview(opengl, shape="sphere", size=(64, 64), light=(0, 1, 0.5),
                              specular=0.0, strength=2.0)
    _, _, upper, lower = halves(bumpy.astype(int) - flat + 128, hit)
    assert upper > lower + 5


def test_directx_map_previewed_as_directx_matches_opengl(domes):
    opengl, directx = domes
    h = dome()
    opengl16, directx16 = (hn.normal_map(h, bits=16, strength=20, edge="clamp", convention=c)
                           for c in ("opengl", "directx"))
    for light in ((-1, 0, 0.5), (0, 1, 0.5), (0.4, -0.7, 0.6)):
        want = hn.render_preview(opengl16, light=light, size=(64, 64))
        got = hn.render_preview(directx16, light=light, size=(64, 64), convention="directx")
        assert_close(got, want)
        # 8 bits cannot store y = 0: it packs to 128 in both conventions, read as +1/255 in
        # OpenGL and -1/255 in DirectX, which moves a highlight by up to 2 levels.
        want = hn.render_preview(opengl, light=light, size=(64, 64))
        got = hn.render_preview(directx, light=light, size=(64, 64), convention="directx")
        assert_close(got, want, tolerance=2)
        assert_close(got, want, silhouette=8)
        if light[1] != 0:
            assert not np.array_equal(hn.render_preview(directx, light=light, size=(64, 64)),
                                      want)


def test_directx_map_previewed_as_opengl_is_flipped_vertically(domes):
    opengl, directx = domes
    hit = quad_pixels((64, 64))
    wrong = hn.render_preview(directx, light=(0, 1, 0.5), size=(64, 64), specular=0.0)
    _, _, upper, lower = halves(wrong, hit)
    assert lower > upper + 20  # lit from above it looks lit from below: a pit, not a dome
    # Reading green the wrong way round mirrors the dome's normals top to bottom, so (without
    # the view-dependent highlight) the image is the right one turned upside down.
    right = hn.render_preview(opengl, light=(0, 1, 0.5), size=(64, 64), specular=0.0)
    assert_close(wrong, right[::-1])
    _, _, upper, lower = halves(right, hit)
    assert upper > lower + 20
    # The same holds for any light; from the side, left and right stay as they were.
    side = hn.render_preview(directx, light=(-1, 0, 0.5), size=(64, 64), specular=0.0)
    assert_close(side, hn.render_preview(opengl, light=(-1, 0, 0.5), size=(64, 64),
                                         specular=0.0)[::-1])
    left, right_half, _, _ = halves(side, hit)
    assert left > right_half + 20


def test_light_direction_convention_on_geometry():
    # The sphere's own normals: light from the right lights the right half, from below the
    # bottom, toward the viewer the middle; the length of the light vector does not matter.
    size = (64, 64)
    hit = hn.render_preview(None, shape="sphere", size=size) != np.uint8([38, 40, 44])
    hit = hit.any(axis=2)
    left, right, upper, lower = halves(hn.render_preview(None, shape="sphere", size=size,
                                                         light=(1, 0, 0.2)), hit)
    assert right > left + 40
    left, right, upper, lower = halves(hn.render_preview(None, shape="sphere", size=size,
                                                         light=(0, -1, 0.2)), hit)
    assert lower > upper + 40
    np.testing.assert_array_equal(
        hn.render_preview(None, shape="sphere", size=size, light=(2, 0, 0.4)),
        hn.render_preview(None, shape="sphere", size=size, light=(1, 0, 0.2)))


def test_cube_faces_carry_the_texture_upright(gravel):
    # Every face shows the texture with u right and v up as seen from outside, so turning the
    # cube by 90 degrees shows the same picture: a check of the whole tangent-frame transform.
    image, packed = gravel
    front = hn.render_preview(packed, albedo=image, shape="cube", size=(48, 48))
    for options in (dict(yaw=90), dict(yaw=-90), dict(yaw=180), dict(pitch=90),
                    dict(pitch=-90)):
        assert_close(hn.render_preview(packed, albedo=image, shape="cube", size=(48, 48),
                                       **options), front)
    # Roll turns the picture: a quarter turn of a square frame moves pixels exactly.
    rolled = hn.render_preview(packed, albedo=image, shape="cube", size=(48, 48), roll=90,
                               light=(0.5, 0.5, 1))
    unrolled = hn.render_preview(packed, albedo=image, shape="cube", size=(48, 48),
                                 light=(0.5, -0.5, 1))
    assert_close(rolled, np.rot90(unrolled))


def test_quad_turned_away_is_not_drawn(gravel):
    _, packed = gravel
    img = hn.render_preview(packed, yaw=180, size=(32, 32))
    assert np.all(img == np.uint8([38, 40, 44]))
    img = hn.render_preview(packed, size=(32, 32), background=(1, 2, 3))
    assert img[0, 0].tolist() == [1, 2, 3]


# -- API ------------------------------------------------------------------------------------------

def test_size_is_width_height_and_odd_widths(gravel):
    image, packed = gravel
    for size in ((1, 1), (9, 3), (61, 17), (17, 61)):
        img = hn.render_preview(packed, albedo=image, shape="sphere", size=size)
        assert img.shape == (size[1], size[0], 3) and img.dtype == np.uint8
    # Widths that are not a multiple of the kernel's 8 lanes are checked pixel by pixel against
    # the references above (67, 58 and 33 wide, among others).


def test_channel_forms_of_the_normal_map(gravel):
    image, packed = gravel
    base = hn.render_preview(packed, albedo=image, size=(40, 40))
    rgba = np.concatenate([packed, np.zeros_like(packed[..., :1])], axis=2)
    np.testing.assert_array_equal(hn.render_preview(rgba, albedo=image, size=(40, 40)), base)
    two = hn.render_preview(packed[..., :2], albedo=image, size=(40, 40))
    assert_close(two, base, tolerance=3)
    strided = np.ascontiguousarray(packed[:, ::-1])[:, ::-1]
    np.testing.assert_array_equal(hn.render_preview(strided, albedo=image, size=(40, 40)), base)
    # Albedo forms: grey (H, W), (H, W, 1), grey+alpha, RGB, RGBA all agree for a grey image.
    grey = image[..., 0]
    for form in (grey, grey[..., None], np.stack([grey, grey * 0], -1),
                 np.stack([grey] * 3, -1), np.stack([grey] * 3 + [grey * 0], -1)):
        np.testing.assert_array_equal(hn.render_preview(packed, albedo=form, size=(40, 40)),
                                      base)
    linear = hn.render_preview(packed, albedo=image.astype(np.float32) / 255, size=(40, 40),
                               albedo_srgb=False)
    assert not np.array_equal(linear, base)
    as16 = hn.render_preview(packed, albedo=image.astype(np.uint16) * 257, size=(40, 40))
    assert_close(as16, base)


def test_compare_and_frames(gravel):
    image, packed = gravel
    opts = dict(albedo=image, shape="sphere", size=(40, 30), light=(-0.3, 0.6, 0.8))
    both = hn.render_preview(packed, compare=True, **opts)
    assert both.shape == (30, 80, 3)
    np.testing.assert_array_equal(both[:, :40], hn.render_preview(None, **opts))
    np.testing.assert_array_equal(both[:, 40:], hn.render_preview(packed, **opts))
    frames = hn.render_preview_frames(packed, frames=4, **opts)
    assert len(frames) == 4
    np.testing.assert_array_equal(frames[0], hn.render_preview(packed, **opts))
    quarter = dict(opts, light=(-0.6, -0.3, 0.8))  # turned 90 degrees counter-clockwise
    np.testing.assert_array_equal(frames[1], hn.render_preview(packed, **quarter))
    pairs = hn.render_preview_frames(packed, frames=2, compare=True, **opts)
    np.testing.assert_array_equal(pairs[0], both)


def test_normal_map_with_preview_keeps_the_map_on_the_device(gravel, rng):
    image, _ = gravel
    for bits, convention in ((8, "opengl"), (16, "directx"), (32, "opengl")):
        options = dict(bits=bits, strength=5.0, filter="sobel5", convention=convention)
        packed, img = hn.normal_map_with_preview(
            image, preview=dict(shape="sphere", size=(48, 40), albedo=image, yaw=20),
            **options)
        np.testing.assert_array_equal(packed, hn.normal_map(image, **options))
        want = hn.render_preview(packed, shape="sphere", size=(48, 40), albedo=image, yaw=20,
                                 convention=convention,
                                 float_encoding="packed" if bits == 32 else "unit")
        np.testing.assert_array_equal(img, want)
    packed, img = hn.normal_map_with_preview(rng.random((16, 24), dtype=np.float32))
    assert packed.shape == (16, 24, 3) and img.shape == (512, 512, 3)
    with pytest.raises(TypeError, match="convention"):
        hn.normal_map_with_preview(image, preview={"convention": "directx"})
    with pytest.raises(TypeError, match="unknown"):
        hn.normal_map_with_preview(image, preview={"colour": 1})
    with pytest.raises(ValueError, match="shape"):
        hn.normal_map_with_preview(image, preview={"shape": "torus"})
    with pytest.raises(ValueError, match="bits"):
        hn.normal_map_with_preview(image, bits=12)


@pytest.mark.parametrize("kwargs, error, words", [
    (dict(shape="torus"), ValueError, "shape"),
    (dict(light=(0, 0, 0)), ValueError, "light"),
    (dict(light=(1, 2)), ValueError, "light"),
    (dict(light=(1, np.nan, 0)), ValueError, "light"),
    (dict(light="up"), ValueError, "light"),
    (dict(size=(0, 10)), ValueError, "size"),
    (dict(size=(10, 10, 3)), ValueError, "size"),
    (dict(size=(10.5, 10)), ValueError, "size"),
    (dict(size=10), TypeError, "size"),
    (dict(yaw=np.inf), ValueError, "yaw"),
    (dict(pitch="1"), TypeError, "pitch"),
    (dict(convention="vulkan"), ValueError, "convention"),
    (dict(strength=np.nan), ValueError, "strength"),
    (dict(ambient=1.5), ValueError, "ambient"),
    (dict(specular=-1), ValueError, "specular"),
    (dict(shininess=0), ValueError, "shininess"),
    (dict(background=(0, 0, 256)), ValueError, "background"),
    (dict(compare=1), TypeError, "compare"),
    (dict(float_encoding="raw"), ValueError, "float_encoding"),
    (dict(albedo_srgb="yes"), TypeError, "albedo_srgb"),
    (dict(albedo=np.zeros((4, 4, 5), np.uint8)), ValueError, "albedo"),
    (dict(albedo=np.zeros((4, 4), np.int32)), TypeError, "albedo"),
    (dict(albedo=[[1, 2]]), TypeError, "albedo"),
])
def test_invalid_options(kwargs, error, words):
    flat = np.full((4, 4, 3), (128, 128, 255), np.uint8)
    with pytest.raises(error, match=words):
        hn.render_preview(flat, **kwargs)


@pytest.mark.parametrize("normal_map, error, words", [
    (np.zeros((4, 4), np.uint8), ValueError, "shape"),
    (np.zeros((4, 4, 1), np.uint8), ValueError, "shape"),
    (np.zeros((0, 4, 3), np.uint8), ValueError, "no pixels"),
    (np.zeros((4, 4, 3), np.int16), TypeError, "uint8, uint16 or float"),
    (np.full((4, 4, 3), np.nan, np.float32), ValueError, "NaN"),
    ("map.png", TypeError, "numpy array"),
])
def test_invalid_normal_maps(normal_map, error, words):
    with pytest.raises(error, match=words):
        hn.render_preview(normal_map)


def test_frames_validation():
    flat = np.full((4, 4, 3), (128, 128, 255), np.uint8)
    for frames in (0, 1001, 2.5, True):
        with pytest.raises(ValueError, match="frames"):
            hn.render_preview_frames(flat, frames=frames)
    with pytest.raises(TypeError, match="unexpected"):
        hn.render_preview_frames(flat, frames=2, lights=3)


def test_readme_image_is_what_the_code_renders(gravel):
    image, packed = gravel
    docs = os.path.join(os.path.dirname(__file__), "..", "docs", "preview_gravel_sphere.png")
    want = hn.render_preview(packed, albedo=image, shape="sphere", size=(384, 384), compare=True)
    assert_close(hn.read_image(docs), want)


def test_docstring_examples():
    for module in (hm, pv):
        result = doctest.testmod(module)
        assert result.failed == 0 and result.attempted > 0, module.__name__


# -- CLI ------------------------------------------------------------------------------------------

@pytest.fixture
def files(tmp_path, gravel):
    image, packed = gravel
    shutil.copy(SAMPLE, tmp_path / "gravel.png")
    hn.write_image(tmp_path / "n.png", packed)
    return tmp_path


def test_cli_preview_options_reach_the_library(files, gravel, capsys):
    image, packed = gravel
    out = files / "p.png"
    args = ["preview", str(files / "n.png"), "-o", str(out), "--albedo",
            str(files / "gravel.png"), "--shape", "cube", "--light", "-0.2,-0.5,1", "--yaw", "30",
            "--pitch", "-15", "--roll", "5", "--size", "72x40", "--directx", "--strength", "1.5",
            "--ambient", "0.2", "--specular", "0.5", "--shininess", "20", "--background",
            "#ff8000", "--device", "pocl"]
    assert main(args) == 0
    assert capsys.readouterr().out.strip() == str(out)
    want = hn.render_preview(packed, albedo=image, shape="cube", light=(-0.2, -0.5, 1), yaw=30,
                             pitch=-15, roll=5, size=(72, 40), convention="directx",
                             strength=1.5, ambient=0.2, specular=0.5, shininess=20,
                             background=(255, 128, 0))
    assert want[0, 0].tolist() == [255, 128, 0]
    np.testing.assert_array_equal(hn.read_image(out), want)
    inp = oiio.ImageInput.open(str(out))
    assert inp.spec().get_string_attribute("oiio:ColorSpace").lower().startswith("srgb")
    inp.close()


def test_cli_preview_default_output_compare_and_overwrite(files, gravel, capsys):
    image, packed = gravel
    assert main(["preview", str(files / "n.png"), "--compare", "--size", "30x20"]) == 0
    out = files / "n_preview.png"
    assert capsys.readouterr().out.strip() == str(out)
    want = hn.render_preview(packed, compare=True, size=(30, 20))
    np.testing.assert_array_equal(hn.read_image(out), want)
    before = out.read_bytes()
    assert main(["preview", str(files / "n.png"), "--size", "30x20"]) == 1
    err = capsys.readouterr().err
    assert "already exists" in err and "Traceback" not in err and err.count("\n") == 1
    assert out.read_bytes() == before
    assert main(["preview", str(files / "n.png"), "--size", "16", "--overwrite", "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert hn.read_image(out).shape == (16, 16, 3)


def test_cli_preview_gif_animation(files, gravel):
    _, packed = gravel
    out = files / "a.gif"
    assert main(["preview", str(files / "n.png"), "-o", str(out), "--frames", "5", "--shape",
                 "sphere", "--size", "40x32", "--fps", "10", "-q"]) == 0
    want = hn.render_preview_frames(packed, frames=5, shape="sphere", size=(40, 32))
    inp = oiio.ImageInput.open(str(out))
    count, shown = 0, None
    try:
        while inp.seek_subimage(count, 0):
            spec = inp.spec()
            assert (spec.width, spec.height) == (40, 32)
            fps = spec.getattribute("FramesPerSecond")
            assert abs(fps[0] / fps[1] - 10) < 0.5
            if count == 0:
                assert spec.get_int_attribute("oiio:LoopCount", -1) == 0
            rgba = inp.read_image(count, 0, 0, 4, "uint8")
            # Later frames leave unchanged pixels transparent: the viewer keeps the last ones.
            shown = rgba[..., :3] if shown is None else np.where(rgba[..., 3:] > 0,
                                                                 rgba[..., :3], shown)
            # A palette per frame: close to the rendered frame, not exact.
            assert np.abs(shown.astype(int) - want[count]).mean() < 2
            count += 1
    finally:
        inp.close()
    assert count == 5


def test_cli_preview_numbered_frames(files, gravel, capsys):
    _, packed = gravel
    assert main(["preview", str(files / "n.png"), "-o", str(files / "f_%02d.png"), "--frames",
                 "3", "--size", "24"]) == 0
    names = [files / f"f_{k:02d}.png" for k in range(3)]
    assert capsys.readouterr().out.split() == [str(n) for n in names]
    want = hn.render_preview_frames(packed, frames=3, size=(24, 24))
    for name, frame in zip(names, want, strict=True):
        np.testing.assert_array_equal(hn.read_image(name), frame)
    assert main(["preview", str(files / "n.png"), "--frames", "2", "--png-frames", "--size",
                 "24", "-q"]) == 0
    assert (files / "n_preview_000.png").exists() and (files / "n_preview_001.png").exists()
    # A frame that exists stops the whole run before anything is written.
    (files / "g_01.png").write_bytes(b"x")
    assert main(["preview", str(files / "n.png"), "-o", str(files / "g_%02d.png"), "--frames",
                 "3", "--size", "24"]) == 1
    assert not (files / "g_00.png").exists()


def test_cli_normal_with_preview(files, gravel, capsys):
    image, _ = gravel
    out, prev = files / "m.png", files / "m_prev.png"
    assert main(["normal", str(files / "gravel.png"), "-o", str(out), "--directx", "--strength",
                 "4", "--preview", str(prev), "--preview-shape", "cube", "--preview-size",
                 "40x30", "--preview-light", "-1,1,1", "--preview-albedo", "input",
                 "--preview-background", "0,0,0"]) == 0
    assert capsys.readouterr().out.split() == [str(out), str(prev)]
    packed = hn.read_image(out)
    np.testing.assert_array_equal(packed, hn.normal_map(image, convention="directx",
                                                        strength=4))
    want = hn.render_preview(packed, albedo=image, shape="cube", size=(40, 30), light=(-1, 1, 1),
                             convention="directx", background=(0, 0, 0))
    np.testing.assert_array_equal(hn.read_image(prev), want)
    # The preview's output is checked before the conversion writes anything.
    assert main(["normal", str(files / "gravel.png"), "-o", str(files / "x.png"), "--preview",
                 str(prev)]) == 1
    assert "already exists" in capsys.readouterr().err and not (files / "x.png").exists()
    with pytest.raises(SystemExit):
        main(["normal", str(files / "gravel.png"), str(files / "n.png"), "--preview",
              str(files / "y.png")])


def test_cli_float_maps_are_read_as_packed(files, gravel, capsys):
    image, packed = gravel
    assert main(["normal", str(files / "gravel.png"), "-o", str(files / "f.exr"), "--bits", "32",
                 "--preview", str(files / "f.png"), "--preview-size", "48", "-q"]) == 0
    assert main(["preview", str(files / "f.exr"), "-o", str(files / "g.png"), "--size", "48",
                 "--shape", "sphere", "-q"]) == 0
    floats = hn.normal_map(image, bits=32)
    want = hn.render_preview(floats, shape="sphere", size=(48, 48), float_encoding="packed")
    np.testing.assert_array_equal(hn.read_image(files / "f.png"), want)
    np.testing.assert_array_equal(hn.read_image(files / "g.png"), want)
    # The 8-bit map differs from the float one by its rounding only.
    assert_close(hn.render_preview(packed, shape="sphere", size=(48, 48)), want, tolerance=3)


@pytest.mark.parametrize("args, words", [
    (["preview", "{tmp}/missing.png"], "missing.png: no such file"),
    (["preview", "{tmp}/junk.png", "-o", "{tmp}/o.png"], "junk.png"),
    (["preview", "{tmp}/grey.png", "-o", "{tmp}/o.png"], "channels"),
    (["preview", "{tmp}/n.png", "-o", "{tmp}/n.png", "--overwrite"], "input"),
    (["preview", "{tmp}/n.png", "-o", "{tmp}/nodir/o.png"], "does not exist"),
    (["preview", "{tmp}/n.png", "--albedo", "{tmp}/missing.png", "-o", "{tmp}/o.png"],
     "missing.png"),
    (["preview", "{tmp}/n.png", "--frames", "3", "-o", "{tmp}/o.png"], "--frames"),
    (["preview", "{tmp}/n.png", "--frames", "3", "-o", "{tmp}/o_%d_%d.png"], "pattern"),
    (["preview", "{tmp}/n.png", "--fps", "500", "--frames", "2"], "--fps"),
    (["preview", "{tmp}/n.png", "--ambient", "2", "-o", "{tmp}/o.png"], "ambient"),
    (["preview", "{tmp}/nan.exr", "-o", "{tmp}/o.png"], "nan.exr: contains NaN"),
    (["preview", "{tmp}/n.png", "--png-frames", "-o", "{tmp}/o.png"], "--png-frames"),
    (["normal", "{tmp}/gravel.png", "-o", "{tmp}/m.png", "--preview", "{tmp}/m.png"],
     "--preview"),
    (["normal", "{tmp}/gravel.png", "-o", "{tmp}/m.png", "--preview", "{tmp}/p.png",
      "--preview-albedo", "{tmp}/missing.png"], "missing.png"),
    (["normal", "{tmp}/gravel.png", "-o", "{tmp}/m.png", "--preview", "{tmp}/gravel.png",
      "--overwrite"], "input"),
])
def test_cli_preview_bad_input(files, capsys, args, words):
    (files / "junk.png").write_bytes(b"not a png at all" * 10)
    hn.write_image(files / "grey.png", np.zeros((4, 4), np.uint8))
    hn.write_image(files / "nan.exr", np.full((4, 4, 3), np.nan, np.float32))
    before = sorted(os.listdir(files))
    argv = [a.format(tmp=files) for a in args]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and err.count("\n") == 1, err
    assert sorted(os.listdir(files)) == before


@pytest.mark.parametrize("option, value", [
    ("--light", "1,2"), ("--light", "a,b,c"), ("--light", "0,0,0"), ("--light", "1,nan,0"),
    ("--size", "0x5"), ("--size", "64x"), ("--size", "wide"), ("--size", "20000x10"),
    ("--shape", "torus"), ("--frames", "0"), ("--frames", "x"), ("--yaw", "inf"),
    ("--strength", "nan"), ("--background", "300,0,0"), ("--background", "#12345"),
    ("--background", "1,2"),
])
def test_cli_preview_bad_arguments_exit_2(option, value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["preview", "n.png", option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "Traceback" not in err
