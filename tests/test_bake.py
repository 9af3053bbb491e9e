"""heightnorm.bake against analytic surfaces, computed independently in float64 numpy."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import bpy_python, needs_bpy

import heightnorm
from heightnorm.bake.raster import rasterize_uvs
from heightnorm.mesh.loading import TriangleMesh, split_quads

trimesh = pytest.importorskip("trimesh")


def grid(n, height=None, normal=None, uv=None, size=1.0):
    """An n x n quad grid over [0, size]^2 at z = height(x, y), UVs uv(x, y) (default x, y)."""
    s = np.linspace(0, size, n + 1)
    x, y = np.meshgrid(s, s)
    x, y = x.ravel(), y.ravel()
    z = np.zeros_like(x) if height is None else height(x, y)
    positions = np.stack([x, y, z], 1)
    uvs = np.stack([x / size, y / size], 1) if uv is None else uv(x / size, y / size)
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], 1)
    tris = split_quads(quads, uvs, positions)
    normals = None if normal is None else normal(x, y)
    return TriangleMesh.from_arrays(positions, tris, normals=normals, uvs=uvs)


def uv_sphere(rings=16, segments=32, radius=1.0):
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    uvs = np.stack([ph / (2 * np.pi), 1 - th / np.pi], -1).reshape(-1, 2)
    a = (np.arange(rings)[:, None] * (segments + 1) + np.arange(segments)).ravel()
    quads = np.stack([a, a + segments + 1, a + segments + 2, a + 1], 1)
    tris = split_quads(quads, uvs, n)
    p0 = n[tris]
    keep = ~(np.all(p0[:, 0] == p0[:, 1], 1) | np.all(p0[:, 1] == p0[:, 2], 1)
             | np.all(p0[:, 0] == p0[:, 2], 1))
    return TriangleMesh.from_arrays(n * radius, tris[keep], normals=n, uvs=uvs)


def icosphere(subdivisions, radius):
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(ico.vertices)
    return TriangleMesh.from_arrays(v * radius, ico.faces, normals=v)


def cube(half=1.0, scale=1.0):
    """A hard-edged cube: 6 faces with their own vertices, in a 3 x 2 UV atlas."""
    faces = [((1, 0, 0), (0, 1, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (0, 0, 1), (1, 0, 0)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
             ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (0, 1, 0), (1, 0, 0))]
    positions, normals, uvs, tris = [], [], [], []
    for k, (n, u, v) in enumerate(faces):
        n, u, v = (np.array(a, float) for a in (n, u, v))
        cx, cy = k % 3, k // 3
        base = len(positions)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            positions.append(half * scale * (n + su * u + sv * v))
            normals.append(n)
            uvs.append([(cx + 0.5 + 0.45 * su) / 3, (cy + 0.5 + 0.45 * sv) / 2])
        tris += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return TriangleMesh.from_arrays(positions, tris, normals=normals, uvs=uvs)


def centre_frames(low, size):
    """Per covered texel centre (float64): texel index, P, N, T, w (independent of the kernel
    except for the texel -> triangle assignment)."""
    tri_of, centre = rasterize_uvs(low.uvs[low.triangles], size, size)
    ys, xs = np.nonzero(centre)
    f = tri_of[ys, xs]
    uv = np.stack([(xs + 0.5) / size, 1 - (ys + 0.5) / size], 1)
    c = low.uvs[low.triangles[f]].astype(np.float64)
    e1, e2, q = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], uv - c[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    u = (q[:, 0] * e2[:, 1] - q[:, 1] * e2[:, 0]) / det
    v = (e1[:, 0] * q[:, 1] - e1[:, 1] * q[:, 0]) / det
    w = np.stack([1 - u - v, u, v], 1)[:, :, None]
    tri = low.triangles[f]
    tangents = low.corner_tangents()[f].astype(np.float64)
    P = (w * low.positions[tri]).sum(1)
    N = (w * low.normals[tri]).sum(1)
    T = (w * tangents[..., :3]).sum(1)
    return ys, xs, P, N, T, tangents[:, 0, 3]


def expected_tangent_space(N, T, sign, h):
    """The inverse of the renderer's decode n = normalize(x T + y B + z N), B = w N x T."""
    B = sign[:, None] * np.cross(N, T)
    M = np.stack([T, B, N], axis=2)
    x = np.linalg.solve(M, h[:, :, None])[..., 0]
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def angle_deg(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1)))


def bumpy(x, y):
    return 0.08 * np.sin(2.0 * x + 0.3) * np.cos(1.5 * y)


@pytest.mark.parametrize("layout", ["plain", "mirrored", "stretched"])
def test_high_equal_low_bakes_flat(layout):
    uv = {"plain": None,
          "mirrored": lambda u, v: np.stack([np.where(u < 0.5, 0.5 - u, u), v], 1),
          "stretched": lambda u, v: np.stack([0.2 + 0.6 * u ** 1.5, 0.1 + 0.3 * v], 1)}[layout]
    mesh = grid(8, height=bumpy, uv=uv)
    if layout == "mirrored":
        assert (mesh.corner_tangents()[..., 3] < 0).any()
    result = heightnorm.bake(mesh, mesh, size=64, margin=2)
    packed = result.packed_normal().astype(int)
    covered = result.coverage
    assert covered.sum() > 500 and result.misses == 0
    assert np.abs(packed[covered] - [128, 128, 255]).max() <= 1


def test_high_equal_low_sphere_bakes_flat():
    mesh = uv_sphere(8, 16)
    result = heightnorm.bake(mesh, mesh, size=64, margin=0)
    packed = result.packed_normal().astype(int)
    assert result.misses == 0
    assert np.abs(packed[result.coverage] - [128, 128, 255]).max() <= 1


def displaced_plane(n=192, amplitude=0.03):
    def h(x, y):
        return amplitude * np.sin(4 * np.pi * x) * np.cos(2 * np.pi * y)

    def normal(x, y):
        hx = amplitude * 4 * np.pi * np.cos(4 * np.pi * x) * np.cos(2 * np.pi * y)
        hy = -amplitude * 2 * np.pi * np.sin(4 * np.pi * x) * np.sin(2 * np.pi * y)
        n = np.stack([-hx, -hy, np.ones_like(hx)], 1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    return grid(n, height=h, normal=normal), normal


def test_displaced_plane_matches_analytic_normals():
    high, normal = displaced_plane()
    low = grid(1)
    size = 96
    result = heightnorm.bake(high, low, size=size, extrusion=0.1, max_distance=0.2,
                             maps=("normal", "height"))
    assert result.misses == 0 and result.coverage.all()
    ys, xs = np.mgrid[0:size, 0:size]
    u, v = (xs + 0.5) / size, 1 - (ys + 0.5) / size
    expected = normal(u.ravel(), v.ravel()).reshape(size, size, 3)
    err = angle_deg(result.normal, expected)
    assert err.mean() < 0.5 and err.max() < 2.0
    # the green channel is +y (OpenGL); DirectX flips it
    dx = heightnorm.bake(high, low, size=size, extrusion=0.1, max_distance=0.2,
                         convention="directx")
    np.testing.assert_allclose(dx.normal[..., 1], -result.normal[..., 1], atol=1e-6)
    # height: the displacement itself
    h = 0.03 * np.sin(4 * np.pi * u) * np.cos(2 * np.pi * v)
    assert np.abs(result.height - h).max() < 2e-3


def test_supersampling_converges():
    high, normal = displaced_plane(n=96, amplitude=0.05)
    low = grid(1)
    kw = dict(size=24, extrusion=0.2, max_distance=0.4, margin=0)
    ref = heightnorm.bake(high, low, samples=64, **kw).normal
    e1 = angle_deg(heightnorm.bake(high, low, samples=1, **kw).normal, ref).mean()
    e16 = angle_deg(heightnorm.bake(high, low, samples=16, **kw).normal, ref).mean()
    assert e16 < 0.5 * e1


def faceted_icosphere(subdivisions, radius):
    """An icosphere with flat-shaded facets (a hard normal per triangle)."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    p = np.asarray(ico.vertices)[ico.faces].reshape(-1, 3) * radius
    return TriangleMesh.from_arrays(p, np.arange(len(p)).reshape(-1, 3),
                                    normals=np.repeat(np.asarray(ico.face_normals), 3, 0))


def nearest_hits(mesh, origins, directions, tmin, tmax):
    """float64 brute force: the hit of smallest |t| in [tmin, tmax] -> (t, triangle)."""
    v = mesh.positions[mesh.triangles].astype(np.float64)
    v0, e1, e2 = v[:, 0], v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    best_t = np.zeros(len(origins))
    best = np.full(len(origins), -1)
    for s in range(0, len(origins), 256):
        o, d = origins[s:s + 256, None], directions[s:s + 256, None]
        p = np.cross(d, e2)
        det = (e1 * p).sum(-1)
        q = np.cross(o - v0, e1)
        u = ((o - v0) * p).sum(-1) / det
        w = (d * q).sum(-1) / det
        t = (e2 * q).sum(-1) / det
        ok = (u >= -1e-9) & (w >= -1e-9) & (u + w <= 1 + 1e-9) & (t >= tmin) & (t <= tmax)
        dist = np.where(ok, np.abs(t), np.inf)
        k = dist.argmin(1)
        rows = np.arange(len(k))
        found = np.isfinite(dist[rows, k])
        best[s:s + 256] = np.where(found, k, -1)
        best_t[s:s + 256] = t[rows, k]
    return best_t, best


def test_low_uv_sphere_against_high_icosphere():
    """A smooth low UV sphere baking a faceted icosphere: each texel sees the facet its ray
    meets (found here by brute force in float64)."""
    low = uv_sphere(12, 24)
    high = faceted_icosphere(3, 1.0)
    size = 64
    extrusion = 0.05
    result = heightnorm.bake(high, low, size=size, margin=0, extrusion=extrusion)
    assert result.misses == 0
    ys, xs, P, N, T, w = centre_frames(low, size)
    d = N / np.linalg.norm(N, axis=1, keepdims=True)
    t, k = nearest_hits(high, P, d, -extrusion, extrusion)
    assert np.all(k >= 0)
    expected = expected_tangent_space(N, T, w, high.normals[high.triangles[k, 0]])
    err = angle_deg(result.normal[ys, xs], expected)
    assert np.median(err) < 0.05 and np.percentile(err, 98) < 0.5
    # facets show: the map is far from flat
    assert np.percentile(angle_deg(result.normal[ys, xs], np.array([0, 0, 1.0])), 90) > 3


def test_hard_cube_gaps_without_cage_none_with_cage():
    low = cube()
    high = icosphere(5, 1.2)
    size = 96
    plain = heightnorm.bake(high, low, size=size, extrusion=0.5, max_distance=1.0, margin=0)
    assert plain.misses > 0.03 * plain.coverage.sum()  # the corners, beyond the sphere
    caged = heightnorm.bake(high, low, size=size, cage=cube(scale=1.6), max_distance=2.0,
                            margin=0)
    assert caged.misses == 0
    ys, xs, P, N, T, w = centre_frames(low, size)
    radial = P / np.linalg.norm(P, axis=1, keepdims=True)
    expected = expected_tangent_space(N, T, w, radial)
    err = angle_deg(caged.normal[ys, xs], expected)
    assert np.percentile(err, 99) < 1.0
    # forward-only from the cage finds the same surface here
    fwd = heightnorm.bake(high, low, size=size, cage=cube(scale=1.6), max_distance=2.0,
                          margin=0, forward_only=True)
    assert fwd.misses == 0
    assert np.percentile(angle_deg(fwd.normal[ys, xs], expected), 99) < 1.0


def test_short_distance_misses_are_counted_and_filled():
    high, _ = displaced_plane(n=64, amplitude=0.05)
    low = grid(1)
    result = heightnorm.bake(high, low, size=32, extrusion=0.002, max_distance=0.004)
    assert 0.5 * 32 * 32 < result.misses < 32 * 32
    assert result.misses == int(result.miss_mask.sum())
    assert np.isfinite(result.normal).all()
    np.testing.assert_allclose(np.linalg.norm(result.normal, axis=2), 1, atol=1e-5)


def test_margin_grows_charts_without_touching_covered_texels():
    plane = grid(4, height=lambda x, y: 0.2 * x, size=2.0)  # one normal everywhere
    high = TriangleMesh.from_arrays(plane.positions - [0.5, 0.5, 0.1], plane.triangles)
    tilted = np.array([-0.2, 0, 1]) / np.hypot(0.2, 1)
    low = grid(2, uv=lambda u, v: np.stack([0.25 + 0.5 * u, 0.25 + 0.5 * v], 1))
    kw = dict(size=64, extrusion=0.3, max_distance=0.6)
    none = heightnorm.bake(high, low, margin=0, **kw)
    grown = heightnorm.bake(high, low, margin=8, **kw)
    cov = none.coverage
    assert none.misses == 0
    np.testing.assert_array_equal(grown.normal[cov], none.normal[cov])
    assert angle_deg(none.normal[cov], tilted).max() < 0.1
    outside = ~cov
    assert np.all(none.normal[outside] == [0, 0, 1])
    from scipy.ndimage import binary_dilation
    ring = binary_dilation(cov, np.ones((3, 3), bool), iterations=8) & outside
    assert ring.sum() > 500 and angle_deg(grown.normal[ring], tilted).max() < 0.1
    far = ~ring & outside
    assert far.any() and np.all(grown.normal[far] == [0, 0, 1])


def test_ao_and_packing():
    low = grid(1)
    high, _ = displaced_plane(n=64, amplitude=0.05)
    result = heightnorm.bake(high, low, size=16, extrusion=0.2, max_distance=0.4,
                             maps="normal,ao", ao_rays=8, ao_distance=0.5)
    assert result.height is None and result.ao.shape == (16, 16)
    assert 0 <= result.ao.min() and result.ao.max() <= 1 and result.ao.min() < result.ao.max()
    flat = heightnorm.bake(low, low, size=8)
    assert flat.packed_normal(16)[4, 4].tolist() == [32768, 32768, 65535]


@pytest.mark.parametrize("kwargs, message", [
    (dict(size=0), "size"), (dict(samples=0), "samples"), (dict(maps=("normal", "x")), "maps"),
    (dict(convention="y-"), "convention"), (dict(extrusion=-1.0), "extrusion"),
    (dict(margin=-1), "margin"), (dict(cage=None, max_distance=float("nan")), "max_distance"),
])
def test_bad_options(kwargs, message):
    mesh = grid(1)
    with pytest.raises((ValueError, TypeError), match=message):
        heightnorm.bake(mesh, mesh, **kwargs)


def test_low_without_uvs_and_bad_cage():
    mesh = grid(1)
    no_uv = TriangleMesh.from_arrays(mesh.positions, mesh.triangles)
    with pytest.raises(ValueError, match="no UVs"):
        heightnorm.bake(mesh, no_uv)
    with pytest.raises(ValueError, match="cage"):
        heightnorm.bake(mesh, mesh, cage=grid(2))


def sheared_quad_obj(path, n=6):
    """An n x n quad grid, bumpy, with sheared UVs: MikkTSpace splits every quad 1-3."""
    y, x = np.mgrid[0:n + 1, 0:n + 1] / n
    z = 0.15 * np.sin(7 * x + 1) * np.cos(5 * y)
    x, y, z = x.ravel(), y.ravel(), z.ravel()
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in zip(x, y, z, strict=True)]
    lines += [f"vt {(a + 0.3 * b) / 1.3:.6f} {b:.6f}" for a, b in zip(x, y, strict=True)]
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i + 1
            lines.append("f " + " ".join(f"{k}/{k}" for k in (a, a + 1, a + n + 2, a + n + 1)))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_obj(path, mesh):
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    if mesh.uvs is not None:
        lines += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
    for tri in mesh.triangles + 1:
        if mesh.uvs is not None:
            lines.append("f " + " ".join(f"{i}/{i}/{i}" for i in tri))
        else:
            lines.append("f " + " ".join(f"{i}//{i}" for i in tri))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_cli_bake_writes_maps(tmp_path, capsys):
    from heightnorm.cli import main
    high, _ = displaced_plane(n=48, amplitude=0.03)
    hp = write_obj(tmp_path / "high.obj", high)
    lp = write_obj(tmp_path / "low.obj", grid(1))
    out = tmp_path / "baked.png"
    args = ["bake", str(hp), str(lp), "-o", str(out), "--size", "32", "--extrusion", "0.1",
            "--max-distance", "0.2", "--maps", "normal,height", "--bits", "16",
            "--miss-mask", str(tmp_path / "miss.png")]
    assert main(args) == 0
    assert "0 missed" in capsys.readouterr().out
    normal = heightnorm.read_image(out)
    assert normal.shape == (32, 32, 3) and normal.dtype == np.uint16
    assert heightnorm.read_image(tmp_path / "baked_height.png").shape[:2] == (32, 32)
    assert heightnorm.read_image(tmp_path / "miss.png").max() == 0
    # refuses to overwrite, names the file; --overwrite replaces
    assert main(args) != 0
    assert "baked.png" in capsys.readouterr().err
    assert main(args + ["--overwrite", "-q"]) == 0


def test_cli_bake_errors(tmp_path, capsys):
    from heightnorm.cli import main
    lp = write_obj(tmp_path / "low.obj", grid(1))
    no_uv = write_obj(tmp_path / "nouv.obj", TriangleMesh.from_arrays(grid(1).positions,
                                                                       grid(1).triangles))
    out = tmp_path / "o.png"
    assert main(["bake", str(tmp_path / "nope.obj"), str(lp), "-o", str(out)]) != 0
    assert "nope.obj" in capsys.readouterr().err
    assert main(["bake", str(lp), str(no_uv), "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert "nouv.obj" in err and "UVs" in err
    assert main(["bake", str(lp), str(lp), "-o", str(lp)]) != 0
    assert not out.exists()


def raster_reference(uv, width, height):
    """float64 brute force of every (triangle, texel) pair: the lowest triangle whose UV
    image holds the texel centre (edges included), else the lowest whose edges, grown by half
    a texel square along their normals, hold it."""
    px = uv[..., 0] * width - 0.5
    py = (1.0 - uv[..., 1]) * height - 0.5
    area = ((px[:, 1] - px[:, 0]) * (py[:, 2] - py[:, 0])
            - (py[:, 1] - py[:, 0]) * (px[:, 2] - px[:, 0]))
    orient = np.where(area > 0, 1.0, -1.0)[:, None, None]
    ys, xs = np.mgrid[0:height, 0:width]
    x, y = xs.ravel()[None, None].astype(float), ys.ravel()[None, None].astype(float)
    ex = (px[:, [1, 2, 0]] - px)[..., None]
    ey = (py[:, [1, 2, 0]] - py)[..., None]
    e = (-ey * x + ex * y + ey * px[..., None] - ex * py[..., None]) * orient
    grow = 0.5 * (np.abs(ex) + np.abs(ey))
    usable = (np.abs(area) > 1e-12)[:, None]
    inside = (e >= 0).all(1) & usable
    touch = (e + grow >= 0).all(1) & usable
    n = len(uv)
    first = lambda m: np.where(m.any(0), m.argmax(0), n)  # noqa: E731
    centre, touched = first(inside), first(touch)
    tri = np.where(centre < n, centre, np.where(touched < n, touched, -1))
    return tri.reshape(height, width), (centre < n).reshape(height, width)


def test_uv_raster_matches_brute_force_float64():
    """The kernel's float32 edge tests give the float64 brute force's texels, overlaps and
    charts running off the layout included."""
    rng = np.random.default_rng(5)
    for width, height in ((64, 48), (37, 91)):
        uv = rng.uniform(-0.1, 1.1, (150, 3, 2))
        uv[::7] = uv[::7].round(1)  # corners on texel edges and centres
        tri, centre = rasterize_uvs(uv, width, height)
        ref_tri, ref_centre = raster_reference(uv, width, height)
        np.testing.assert_array_equal(centre, ref_centre)
        np.testing.assert_array_equal(tri, ref_tri)


@needs_bpy
def test_bake_matches_blender_cycles_on_its_own_obj_files(tmp_path):
    """Blender 5's Cycles bake of a displaced, subdivided Suzanne into the quad Suzanne: the
    same map from the same OBJ files, texel for texel (quads split 0-2 as Blender bakes them,
    tangents MikkTSpace's of the quads); with MikkTSpace's split the quads it splits 1-3
    differ."""
    size, extrusion, distance = 256, 0.05, 0.1
    script = Path(__file__).parent / "blender" / "blender_bake.py"
    done = subprocess.run([bpy_python(), str(script), str(tmp_path), str(size), str(extrusion),
                           str(distance)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    info = json.loads(done.stdout.strip().splitlines()[-1])
    assert info["low_quads"] > 400
    theirs = np.load(tmp_path / "blender_normal.npy")[..., :3] * 2 - 1
    theirs /= np.linalg.norm(theirs, axis=-1, keepdims=True)
    high = heightnorm.load_mesh(tmp_path / "high.obj")
    angles = {}
    for quads in ("fixed", "mikktspace"):
        low = heightnorm.load_mesh(tmp_path / "low.obj", quads=quads)
        result = heightnorm.bake(high, low, size=size, extrusion=extrusion,
                                 max_distance=distance, forward_only=True, margin=0)
        _, centre = rasterize_uvs(low.uvs[low.triangles], size, size)
        use = centre & ~result.miss_mask
        cos = (result.normal[use] * theirs[use]).sum(-1)
        angles[quads] = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    fixed = angles["fixed"]
    assert np.median(fixed) < 0.01 and np.percentile(fixed, 99) < 0.5, \
        (np.median(fixed), np.percentile(fixed, 99))
    assert (fixed > 5).mean() < 0.01  # chart borders and grazing rays
    assert np.percentile(angles["mikktspace"], 95) > 3  # the split matters


def test_cli_bake_quads_picks_the_low_polys_triangulation(tmp_path):
    """heightnorm bake --quads: the library's bake of the low poly loaded with that split; on
    quads MikkTSpace splits 1-3 the two maps differ."""
    from heightnorm.cli import main
    low_path = sheared_quad_obj(tmp_path / "low.obj")
    high = grid(48, height=lambda x, y: 0.15 * np.sin(7 * x + 1) * np.cos(5 * y)
                + 0.02 * np.sin(23 * x) * np.cos(19 * y))
    high_path = write_obj(tmp_path / "high.obj", high)
    maps = {}
    for quads in ("fixed", "mikktspace"):
        out = tmp_path / f"{quads}.png"
        assert main(["bake", str(high_path), str(low_path), "-o", str(out), "--size", "32",
                     "--bits", "16", "--quads", quads, "-q"]) == 0
        maps[quads] = heightnorm.read_image(out)
        result = heightnorm.bake(heightnorm.load_mesh(high_path),
                                 heightnorm.load_mesh(low_path, quads=quads), size=32)
        np.testing.assert_array_equal(maps[quads], result.packed_normal(bits=16))
    assert not np.array_equal(maps["fixed"], maps["mikktspace"])
