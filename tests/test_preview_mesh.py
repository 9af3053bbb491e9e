"""render_preview(mesh=...) and `heightnorm preview --mesh`: a baked map previews like the
high poly it came from (MikkTSpace decoding, no seams)."""

import numpy as np
import pytest

import heightnorm
from heightnorm.mesh.loading import TriangleMesh

trimesh = pytest.importorskip("trimesh")

from test_bake import sheared_quad_obj, uv_sphere, write_obj  # noqa: E402


def faceted_icosphere_with_uvs(subdivisions):
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    p = np.asarray(ico.vertices)[ico.faces].reshape(-1, 3)
    n = np.repeat(np.asarray(ico.face_normals), 3, 0)
    uv = np.tile([[0, 0], [1, 0], [0, 1]], (len(ico.faces), 1))  # any UVs: the map is flat
    return TriangleMesh.from_arrays(p, np.arange(len(p)).reshape(-1, 3), normals=n, uvs=uv)


def _erode(mask, steps):
    out = mask.copy()
    for _ in range(steps):
        out[1:] &= mask[:-1]
        out[:-1] &= mask[1:]
        out[:, 1:] &= mask[:, :-1]
        out[:, :-1] &= mask[:, 1:]
        mask = out.copy()
    return out


def test_baked_map_on_low_looks_like_high():
    low = uv_sphere(12, 24)
    high = faceted_icosphere_with_uvs(2)
    baked = heightnorm.bake(high, low, size=256, margin=8, samples=4)
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    kw = dict(size=(96, 96), light=(-0.5, 0.5, 1), specular=0.0, yaw=20, pitch=10)
    reference = heightnorm.render_preview(flat, mesh=high, **kw).astype(int)
    mapped = heightnorm.render_preview(baked.normal, mesh=low, **kw).astype(int)
    smooth = heightnorm.render_preview(flat, mesh=low, **kw).astype(int)
    background = np.all(reference == reference[0, 0], axis=2)
    inside = _erode(~background, 4)
    assert inside.sum() > 3000
    mapped_err = np.abs(mapped - reference)[inside].mean()
    smooth_err = np.abs(smooth - reference)[inside].mean()
    assert mapped_err < 2.0 and mapped_err < 0.25 * smooth_err


def test_camera_frames_the_bounding_sphere():
    """The same mesh scaled and moved renders the same image."""
    low = uv_sphere(8, 16)
    moved = TriangleMesh.from_arrays(low.positions * 50 + [10, -3, 7], low.triangles,
                                     normals=low.normals, uvs=low.uvs)
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    a = heightnorm.render_preview(flat, mesh=low, size=(48, 40)).astype(int)
    b = heightnorm.render_preview(flat, mesh=moved, size=(48, 40)).astype(int)
    assert np.abs(a - b).max() <= 1
    assert not np.all(a == a[0, 0])


def test_cli_preview_mesh(tmp_path):
    from heightnorm.cli import main
    low = uv_sphere(8, 16)
    path = write_obj(tmp_path / "low.obj", low)
    flat = np.full((8, 8, 3), [128, 128, 255], np.uint8)
    heightnorm.write_image(tmp_path / "n.png", flat)
    out = tmp_path / "p.png"
    assert main(["preview", str(tmp_path / "n.png"), "--mesh", str(path), "-o", str(out),
                 "--size", "40x32", "-q"]) == 0
    assert heightnorm.read_image(out).shape == (32, 40, 3)
    assert main(["preview", str(tmp_path / "n.png"), "--mesh", str(tmp_path / "none.obj"),
                 "-o", str(tmp_path / "q.png")]) != 0
    assert not (tmp_path / "q.png").exists()


def test_frames_on_a_mesh():
    low = uv_sphere(8, 16)
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    frames = heightnorm.render_preview_frames(flat, frames=3, mesh=low, size=(32, 32))
    assert len(frames) == 3 and frames[0].shape == (32, 32, 3)
    assert np.array_equal(frames[0], heightnorm.render_preview(flat, mesh=low, size=(32, 32)))
    assert not np.array_equal(frames[0], frames[1])  # the light moved


def test_cli_quads_picks_the_triangulation(tmp_path):
    """--quads fixed (default) and mikktspace render the library's images for each split, and
    the two differ on a bumpy grid whose quads MikkTSpace splits the other way."""
    from heightnorm.cli import main
    path = sheared_quad_obj(tmp_path / "grid.obj")
    normal = np.full((16, 16, 3), [150, 110, 230], np.uint8)
    heightnorm.write_image(tmp_path / "n.png", normal)
    images = {}
    for quads in ("fixed", "mikktspace"):
        out = tmp_path / f"{quads}.png"
        extra = [] if quads == "fixed" else ["--quads", quads]
        assert main(["preview", str(tmp_path / "n.png"), "--mesh", str(path), "-o", str(out),
                     "--size", "48x40", "-q", *extra]) == 0
        images[quads] = heightnorm.read_image(out)
        mesh = heightnorm.load_mesh(path, quads=quads)
        np.testing.assert_array_equal(
            images[quads], heightnorm.render_preview(normal, mesh=mesh, size=(48, 40)))
    assert not np.array_equal(images["fixed"], images["mikktspace"])
