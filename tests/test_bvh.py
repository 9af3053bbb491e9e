"""The hierarchy and its OpenCL traversal against brute-force ray-triangle tests in numpy."""

import numpy as np
import pytest

from heightnorm.mesh.bvh import MAX_LEAF, NODE_ROWS, build_bvh, trace_rays


def brute_force(positions, triangles, origins, directions, tmin, tmax):
    """float64 Moller-Trumbore of every ray against every triangle: the hit of smallest |t|
    in [tmin, tmax] (t, triangle, u, v), triangle -1 for none."""
    v = positions[triangles].astype(np.float64)
    v0, e1, e2 = v[:, 0], v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    o = origins[:, None, :].astype(np.float64)
    d = directions[:, None, :].astype(np.float64)
    p = np.cross(d, e2)
    det = (e1 * p).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o - v0
        u = (s * p).sum(-1) * inv
        q = np.cross(s, e1)
        w = (d * q).sum(-1) * inv
        t = (e2 * q).sum(-1) * inv
    ok = (det != 0) & (u >= 0) & (w >= 0) & (u + w <= 1)
    ok &= (t >= np.asarray(tmin)[..., None]) & (t <= np.asarray(tmax)[..., None])
    dist = np.where(ok, np.abs(t), np.inf)
    best = dist.argmin(axis=1)
    rows = np.arange(len(origins))
    hit = np.isfinite(dist[rows, best])
    return (np.where(hit, t[rows, best], 0), np.where(hit, best, -1), u[rows, best],
            w[rows, best], np.sort(dist, axis=1))


def random_soup(rng, n):
    centres = rng.uniform(-1, 1, (n, 1, 3))
    return (centres + 0.15 * rng.standard_normal((n, 3, 3))).reshape(-1, 3), \
        np.arange(3 * n).reshape(-1, 3)


def check_against_brute_force(positions, triangles, origins, directions, tmin, tmax):
    bvh = build_bvh(positions, triangles)
    t, tri, uv = trace_rays(bvh, origins, directions, tmin=tmin, tmax=tmax)
    ref_t, ref_tri, ref_u, ref_v, sorted_dist = brute_force(positions, triangles, origins,
                                                            directions, tmin, tmax)
    # a near tie (two hits within float32 noise, or a hit grazing an edge) may go either way
    with np.errstate(invalid="ignore"):  # rays that miss: inf - inf, not a tie
        tie = (sorted_dist[:, 1] - sorted_dist[:, 0]) < 1e-4
    clear = ~tie
    assert (tri[clear] == ref_tri[clear]).mean() > 0.998
    same = clear & (tri == ref_tri) & (ref_tri >= 0)
    np.testing.assert_allclose(t[same], ref_t[same], atol=1e-4)
    np.testing.assert_allclose(uv[same, 0], ref_u[same], atol=1e-4)
    np.testing.assert_allclose(uv[same, 1], ref_v[same], atol=1e-4)
    return bvh, ref_tri


def test_random_soup_forward_rays():
    rng = np.random.default_rng(0)
    positions, triangles = random_soup(rng, 1500)
    origins = rng.uniform(-1.5, 1.5, (2000, 3))
    directions = rng.standard_normal((2000, 3))
    bvh, ref_tri = check_against_brute_force(positions, triangles, origins, directions,
                                             0.0, np.inf)
    assert (ref_tri >= 0).mean() > 0.3  # the test sees many hits
    assert bvh.depth < 40


def test_both_directions_window_per_ray():
    """tmin < 0: the nearest hit on either side of the origin, windows differing per ray."""
    rng = np.random.default_rng(1)
    positions, triangles = random_soup(rng, 1000)
    origins = rng.uniform(-1.2, 1.2, (2000, 3))
    directions = rng.standard_normal((2000, 3)) * rng.uniform(0.5, 2, (2000, 1))
    tmin = -rng.uniform(0, 0.5, 2000)
    tmax = rng.uniform(0, 0.5, 2000)
    _, ref_tri = check_against_brute_force(positions, triangles, origins, directions, tmin, tmax)
    assert (ref_tri >= 0).mean() > 0.2


def test_structure_covers_every_triangle_once():
    rng = np.random.default_rng(2)
    positions, triangles = random_soup(rng, 1000)
    bvh = build_bvh(positions, triangles)
    assert sorted(bvh.tri_index.tolist()) == list(range(1000))
    nodes = bvh.nodes.reshape(-1, NODE_ROWS, 4)
    child = nodes[:, 6].view(np.int32)  # (n_nodes, 4 lanes)
    count = nodes[:, 7].view(np.int32)
    leaf = count > 0
    assert count[leaf].sum() == 1000 and count.max() <= MAX_LEAF
    # every inner lane names a node, each node but the root exactly once
    inner = child[count == 0]
    assert sorted(inner.tolist()) == list(range(1, len(nodes)))
    # every triangle lies inside its leaf's box; the leaves cover the triangles once
    tris = bvh.tris.reshape(-1, 3, 4)[:, :, :3]
    corners = np.stack([tris[:, 0], tris[:, 0] + tris[:, 1], tris[:, 0] + tris[:, 2]], 1)
    covered = np.zeros(1000, int)
    for node, lane in zip(*np.nonzero(leaf), strict=True):
        first, n = child[node, lane], count[node, lane]
        covered[first:first + n] += 1
        c = corners[first:first + n].reshape(-1, 3)
        assert np.all(c >= nodes[node, 0:3, lane] - 1e-6)
        assert np.all(c <= nodes[node, 3:6, lane] + 1e-6)
    assert np.all(covered == 1)
    # each inner lane's box holds its node's four boxes
    for node, lane in zip(*np.nonzero(count == 0), strict=True):
        sub = nodes[child[node, lane]]
        valid = sub[7].view(np.int32) >= 0
        assert np.all(sub[0:3, valid] >= nodes[node, 0:3, lane, None] - 1e-6)
        assert np.all(sub[3:6, valid] <= nodes[node, 3:6, lane, None] + 1e-6)
    assert bvh.wide_depth <= (bvh.depth + 2) // 2 + 1


def test_coincident_centroids_and_grid_mesh():
    """Identical triangles (no SAH split possible) and an axis-aligned grid (zero extents)."""
    positions = np.tile(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), (50, 1))
    triangles = np.arange(150).reshape(-1, 3)
    bvh = build_bvh(positions, triangles)
    t, tri, _ = trace_rays(bvh, [[0.2, 0.2, 1.0]], [[0, 0, -1.0]])
    assert tri[0] >= 0 and t[0] == pytest.approx(1.0)
    n = 40
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    tris = np.concatenate([np.stack([a, a + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + n + 1],
                                                                       1)])
    rng = np.random.default_rng(3)
    origins = np.concatenate([rng.uniform(0.01, 0.99, (500, 2)), rng.uniform(-1, 1, (500, 1))],
                             1)
    directions = np.tile([0, 0, 1.0], (500, 1))
    t, tri, _ = trace_rays(build_bvh(grid, tris), origins, directions, tmin=-2, tmax=2)
    np.testing.assert_allclose(t, -origins[:, 2], atol=1e-6)
    assert np.all(tri >= 0)


def test_misses_and_errors():
    bvh = build_bvh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    t, tri, _ = trace_rays(bvh, [[2, 2, 1], [0.2, 0.2, 1]], [[0, 0, -1], [0, 0, 1]])
    assert tri.tolist() == [-1, -1]
    with pytest.raises(ValueError, match="empty"):
        build_bvh(np.zeros((3, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="index vertices"):
        build_bvh(np.zeros((3, 3)), [[0, 1, 3]])
