"""MikkTSpace tangents against Blender's (a fixture made once with the bpy wheel) and by hand."""

from pathlib import Path

import numpy as np
import pytest

import heightnorm
from heightnorm.mesh.loading import split_quads

FIXTURE = Path(__file__).parent / "data" / "mikktspace_blender.npz"
CASES = ["sphere", "mirrored", "stretched", "hard_stretched", "degenerate"]


def _blender_case(name):
    data = np.load(FIXTURE)
    get = lambda key: data[f"{name}/{key}"]  # noqa: E731
    positions, uvs = get("positions"), get("uvs")
    tris = []
    for start, total in zip(get("loop_start"), get("loop_total"), strict=True):
        if total == 3:
            tris.append([[start, start + 1, start + 2]])
        else:
            tris.append(split_quads([[start, start + 1, start + 2, start + 3]], uvs, positions))
    return positions, get("normals"), uvs, np.concatenate(tris), get("tangents"), get("signs")


@pytest.mark.parametrize("name", CASES)
def test_matches_blender(name):
    """Blender 5.0.1's loop tangents (mesh.calc_tangents): seams, mirrored U, quads whose split
    diagonal matters, hard edges and a degenerate triangle."""
    positions, normals, uvs, tris, tangents, signs = _blender_case(name)
    out = heightnorm.mikktspace_tangents(positions, normals, uvs, tris)
    assert out.shape == (len(tris), 3, 4) and out.dtype == np.float32
    np.testing.assert_allclose(out[..., :3], tangents[tris], atol=2e-5)
    np.testing.assert_array_equal(out[..., 3], signs[tris])


def test_mirrored_case_has_both_signs():
    *_, tris, _, signs = _blender_case("mirrored")
    assert set(np.unique(signs[tris])) == {-1.0, 1.0}


def _plane(uvs):
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    n = np.tile(np.float32([0, 0, 1]), (4, 1))
    return p, n, np.asarray(uvs, np.float32), np.array([[0, 1, 2], [0, 2, 3]])


def test_plane_frames_follow_uv_directions():
    p, n, uv, tri = _plane([[0, 0], [1, 0], [1, 1], [0, 1]])
    out = heightnorm.mikktspace_tangents(p, n, uv, tri)
    np.testing.assert_allclose(out.reshape(-1, 4), np.tile([1, 0, 0, 1], (6, 1)), atol=1e-6)
    # u along -y (rotated UVs): T = dP/du = -y direction... u grows with y here
    out = heightnorm.mikktspace_tangents(p, n, [[0, 0], [0, 1], [1, 1], [1, 0]], tri)
    np.testing.assert_allclose(out[..., :3].reshape(-1, 3), np.tile([0, 1, 0], (6, 1)),
                               atol=1e-6)
    assert np.all(out[..., 3] == -1)  # u along y, v along x: mirrored


def test_seam_splits_a_vertex_but_not_welded_corners():
    """Corners with equal position, normal and UV share one frame; a UV seam (same position,
    different UV) does not weld, and a smooth fan averages its triangles' T."""
    rng = np.random.default_rng(1)
    p = np.array([[0, 0, 0], [1, 0, 0.3], [0, 1, -0.2], [-1, 0, 0.1], [0, -1, 0.25]], np.float32)
    n = np.tile(np.float32([0, 0, 1]), (5, 1))
    uv = (p[:, :2] * 0.4 + 0.5 + 0.02 * rng.standard_normal((5, 2))).astype(np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    out = heightnorm.mikktspace_tangents(p, n, uv, tri)
    centre = out[:, 0]  # corner 0 of every triangle is the welded centre vertex
    np.testing.assert_allclose(centre, np.broadcast_to(centre[0], centre.shape), atol=1e-6)
    # the same fan with a seam: triangle 2 and 3 get their own copy of the centre at another UV
    p2 = np.vstack([p, p[:1]])
    n2 = np.vstack([n, n[:1]])
    uv2 = np.vstack([uv, uv[:1] + [[0.01, 0]]]).astype(np.float32)
    tri2 = tri.copy()
    tri2[2:, 0] = 5
    out2 = heightnorm.mikktspace_tangents(p2, n2, uv2, tri2)
    assert np.abs(out2[0, 0, :3] - out2[2, 0, :3]).max() > 1e-4
    assert np.all(out2[..., 3] == 1)
    np.testing.assert_allclose(out2[0, 0], out2[1, 0], atol=1e-6)
    np.testing.assert_allclose(out2[2, 0], out2[3, 0], atol=1e-6)


def test_tangents_are_unit_and_orthogonal_to_normals():
    positions, normals, uvs, tris, *_ = _blender_case("sphere")
    out = heightnorm.mikktspace_tangents(positions, normals, uvs, tris)
    np.testing.assert_allclose(np.linalg.norm(out[..., :3], axis=-1), 1, atol=1e-5)
    np.testing.assert_allclose((out[..., :3] * normals[tris]).sum(-1), 0, atol=1e-5)


def test_degenerate_triangle_copies_a_neighbour():
    positions, normals, uvs, tris, *_ = _blender_case("degenerate")
    out = heightnorm.mikktspace_tangents(positions, normals, uvs, tris)
    # triangle 4 has corners 1 and 6 at one position: corner 0 (vertex 1) copies triangle 0's
    np.testing.assert_array_equal(out[4, 0], out[0, 1])


def test_split_quads_shorter_uv_diagonal():
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    assert split_quads([[0, 1, 2, 3]], uv * [1, 1]).tolist() == [[0, 1, 2], [0, 2, 3]]  # tie
    squeezed = uv.copy()
    squeezed[2] = [2, 2]  # 0-2 longer
    assert split_quads([[0, 1, 2, 3]], squeezed).tolist() == [[0, 1, 3], [1, 2, 3]]


@pytest.mark.parametrize("bad, message", [
    (dict(uvs=np.zeros((2, 2))), "same length"),
    (dict(triangles=[[0, 1, 5]]), "index vertices"),
    (dict(normals=np.full((3, 3), np.nan)), "NaN"),
    (dict(positions=np.zeros((3, 2))), "shape"),
])
def test_bad_input(bad, message):
    args = dict(positions=np.eye(3), normals=np.eye(3), uvs=np.eye(3)[:, :2],
                triangles=[[0, 1, 2]])
    args.update(bad)
    with pytest.raises((ValueError, TypeError), match=message):
        heightnorm.mikktspace_tangents(args["positions"], args["normals"], args["uvs"],
                                       args["triangles"])
