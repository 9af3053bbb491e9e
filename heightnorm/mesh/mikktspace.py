"""MikkTSpace tangents (Mikkelsen; mmikk/MikkTSpace, mikktspace.c), written in numpy.

The standard tangent frame of Blender, Unity, Unreal and glTF: a normal map baked in it and
rendered with it has no seams. Written here from the published algorithm, vectorised:

1. Corners with bitwise identical position, normal and UV are *welded* into one vertex.
2. Triangles with two corners at the same position are *degenerate*: they take no part and
   their corners copy the frame of the first good corner of the same welded vertex.
3. Each good triangle gets ``T = dP/du`` and ``B = dP/dv`` directions from its UV derivatives;
   it *preserves orientation* when its signed UV area is positive. Triangles whose UVs have no
   area (or whose T or B vanish) "group with any": they take the orientation of the first
   neighbour group that reaches them and add nothing to the sums.
4. Around each welded vertex, triangles that share an edge and have the same orientation form a
   *group* (so mirrored UV halves and hard edges split the vertex); the vertex's tangent in a
   group is the corner-angle weighted mean of the members' T projected onto the vertex normal.
5. The sign ``w`` is +1 for orientation-preserving groups, -1 for mirrored ones, and the
   bitangent a renderer uses is ``B = w * cross(N, T)``.

Results are per corner: a welded vertex can have several frames (do not write them back through
the index list). Differences from ``mikktspace.c``: the sub-groups split by the angular
threshold (180 degrees by default, which in practice splits only exactly opposite tangents)
are not made; the order in which a zero-UV-area triangle is reached is the lowest neighbouring
triangle index rather than the C code's depth-first order; the arithmetic is float64.
"""

from __future__ import annotations

import numpy as np

__all__ = ["mikktspace_tangents"]

#: ``NotZero`` in mikktspace.c: |x| > FLT_MIN.
_FLT_MIN = float(np.finfo(np.float32).tiny)


def _check(name, value, cols, integer=False) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise ValueError(f"{name} must have shape (N, {cols}), not {arr.shape}")
    if integer:
        if arr.dtype.kind not in "iu":
            raise TypeError(f"{name} must be an integer array, not {arr.dtype}")
    else:
        if arr.dtype.kind not in "fiu":
            raise TypeError(f"{name} must be a numeric array, not {arr.dtype}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def _normalize_nonzero(v: np.ndarray) -> np.ndarray:
    length = np.sqrt((v * v).sum(-1, keepdims=True))
    return np.where(length > _FLT_MIN, v / np.where(length > _FLT_MIN, length, 1.0), v)


def _components(a: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """Connected-component labels of ``count`` nodes and edges a-b (scipy's union-find)."""
    if not len(a):
        return np.arange(count)
    # imported here: scipy.sparse costs ~0.1 s, and importing heightnorm should not pay it
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(count, count))
    return connected_components(graph, directed=False)[1]


def mikktspace_tangents(positions, normals, uvs, triangles) -> np.ndarray:
    """MikkTSpace tangents and signs for every triangle corner.

    Parameters
    ----------
    positions, normals : array_like
        (N, 3) vertex positions and unit normals.
    uvs : array_like
        (N, 2) texture coordinates (v up the image, as in OBJ and Blender).
    triangles : array_like
        (M, 3) integer vertex indices, counter-clockwise seen from the front. Split quads with
        :func:`heightnorm.mesh.loading.split_quads` (along the shorter UV diagonal, as
        MikkTSpace does); :func:`heightnorm.load_mesh` already has.

    Returns
    -------
    ndarray
        float32 (M, 3, 4): per corner the unit tangent (x, y, z), orthogonal to the corner's
        normal, and the sign w = +1.0 or -1.0 (-1 where the UVs are mirrored); the bitangent is
        ``w * cross(N, T)``.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    >>> n = np.tile(np.float32([0, 0, 1]), (3, 1))
    >>> uv = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    >>> heightnorm.mikktspace_tangents(p, n, uv, [[0, 1, 2]])[0, 0]
    array([1., 0., 0., 1.], dtype=float32)
    >>> heightnorm.mikktspace_tangents(p, n, uv * [-1, 1], [[0, 1, 2]])[0, 0]  # mirrored
    array([-1.,  0.,  0., -1.], dtype=float32)
    """
    positions = _check("positions", positions, 3)
    normals = _check("normals", normals, 3)
    uvs = _check("uvs", uvs, 2)
    tri = _check("triangles", np.asarray(triangles).reshape(-1, 3)
                 if np.asarray(triangles).size == 0 else triangles, 3, integer=True)
    n_vert = positions.shape[0]
    if normals.shape[0] != n_vert or uvs.shape[0] != n_vert:
        raise ValueError(f"positions, normals and uvs must have the same length, not "
                         f"{n_vert}, {normals.shape[0]} and {uvs.shape[0]}")
    if tri.size and (tri.min() < 0 or tri.max() >= n_vert):
        raise ValueError(f"triangles must index vertices 0..{n_vert - 1}")
    n_tri = tri.shape[0]
    out = np.zeros((n_tri, 3, 4), np.float32)
    if n_tri == 0:
        return out
    tri = tri.astype(np.int64)
    p32 = positions.astype(np.float32)[tri]  # (M, 3, 3), the values MikkTSpace compares
    n32 = normals.astype(np.float32)[tri]
    t32 = uvs.astype(np.float32)[tri]

    # 1. weld corners with identical position, normal and UV (corners naming one vertex are
    #    identical already, so the vertices are welded and the corners take their vertex's id)
    used = np.unique(tri)
    vertex_key = np.ascontiguousarray(np.concatenate(
        [positions[used], normals[used], uvs[used]], axis=1).astype(np.float32))
    _, vertex_weld = np.unique(vertex_key.view(np.dtype((np.void, 32))).reshape(-1),
                               return_inverse=True)
    lookup = np.zeros(n_vert, np.int64)
    lookup[used] = vertex_weld.reshape(-1)
    weld = lookup[tri]

    # 2. degenerate triangles: two corners at the same position
    same = lambda a, b: np.all(p32[:, a] == p32[:, b], axis=1)  # noqa: E731
    degenerate = same(0, 1) | same(0, 2) | same(1, 2)
    good = ~degenerate

    # 3. per-triangle T and B directions from the UV derivatives
    p = p32.astype(np.float64)
    t = t32.astype(np.float64)
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    t21, t31 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area2 = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]
    orient = area2 > 0
    vos = t31[:, 1:2] * d1 - t21[:, 1:2] * d2
    vot = -t31[:, 0:1] * d1 + t21[:, 0:1] * d2
    len_s = np.linalg.norm(vos, axis=1)
    len_t = np.linalg.norm(vot, axis=1)
    has_area = np.abs(area2) > _FLT_MIN
    sign = np.where(orient, 1.0, -1.0)[:, None]
    vos = np.where((has_area & (len_s > _FLT_MIN))[:, None],
                   sign * vos / np.where(len_s > _FLT_MIN, len_s, 1.0)[:, None], 0.0)
    vot = np.where((has_area & (len_t > _FLT_MIN))[:, None],
                   sign * vot / np.where(len_t > _FLT_MIN, len_t, 1.0)[:, None], 0.0)
    abs_area = np.where(has_area, np.abs(area2), 1.0)
    mag_s = np.where(has_area, len_s / abs_area, 0.0)
    mag_t = np.where(has_area, len_t / abs_area, 0.0)
    with_any = ~(has_area & (mag_s > _FLT_MIN) & (mag_t > _FLT_MIN))

    # neighbours across each edge (corner i -> i + 1) among the good triangles
    nxt = [1, 2, 0]
    a_v, b_v = weld, weld[:, nxt]
    n_weld = int(weld.max()) + 1
    key = a_v * n_weld + b_v
    key_rev = b_v * n_weld + a_v
    good_idx = np.nonzero(good)[0]
    edge_keys = key[good_idx].reshape(-1)
    order = np.argsort(edge_keys, kind="stable")
    sorted_keys = edge_keys[order]
    rev = key_rev[good_idx].reshape(-1)
    # search the reversed edges in sorted order (cache-friendly: 10x faster on 1M triangles)
    rev_order = np.argsort(rev)
    pos = np.empty_like(rev_order)
    pos[rev_order] = np.searchsorted(sorted_keys, rev[rev_order])
    found = (pos < len(sorted_keys)) & (sorted_keys[np.minimum(pos, len(sorted_keys) - 1)]
                                        == rev)
    neighbour = np.full((n_tri, 3), -1, np.int64)
    nb_good = np.where(found, good_idx[order[np.minimum(pos, len(order) - 1)] // 3], -1)
    neighbour[good_idx] = nb_good.reshape(-1, 3)

    # zero-area triangles take the orientation of a neighbour (lowest index first)
    resolved = good & ~with_any
    pending = good & with_any
    while pending.any():
        idx = np.nonzero(pending)[0]
        nb = neighbour[idx]
        ok = (nb >= 0) & resolved[np.maximum(nb, 0)]
        cand = np.where(ok, nb, n_tri)
        first = cand.min(axis=1)
        take = first < n_tri
        if not take.any():
            break
        orient[idx[take]] = orient[first[take]]
        resolved[idx[take]] = True
        pending[idx[take]] = False

    # 4. groups: corners of one welded vertex linked across shared edges, same orientation
    edges_a, edges_b = [], []
    for i in range(3):
        for edge in (i, (i + 2) % 3):  # the two edges touching corner i
            g = neighbour[:, edge]
            f = np.nonzero(g >= 0)[0]
            g = g[f]
            v = weld[f, i]
            match = weld[g] == v[:, None]  # which corner of g is the same vertex
            has = match.any(axis=1) & (orient[f] == orient[g])
            j = match.argmax(axis=1)
            edges_a.append(f[has] * 3 + i)
            edges_b.append(g[has] * 3 + j[has])
    labels = _components(np.concatenate(edges_a), np.concatenate(edges_b), 3 * n_tri)

    # corner-angle weighted sums of the projected T, per group
    n64 = n32.astype(np.float64)
    prev = [2, 0, 1]
    v1 = p[:, prev] - p  # p0 - p1 in the C code (previous corner minus this one)
    v2 = p[:, nxt] - p
    proj = lambda v: _normalize_nonzero(v - (v * n64).sum(-1, keepdims=True) * n64)  # noqa: E731
    v1, v2 = proj(v1), proj(v2)
    angle = np.arccos(np.clip((v1 * v2).sum(-1), -1.0, 1.0))  # (M, 3)
    os_c = proj(np.broadcast_to(vos[:, None, :], (n_tri, 3, 3)))
    contributes = (good & ~with_any)[:, None] & np.ones((1, 3), bool)
    weight = np.where(contributes, angle, 0.0).reshape(-1)
    weighted = os_c.reshape(-1, 3) * weight[:, None]
    sums = np.stack([np.bincount(labels, weighted[:, k], minlength=3 * n_tri)
                     for k in range(3)], axis=1)
    tangent = _normalize_nonzero(sums[labels]).reshape(n_tri, 3, 3)
    w = np.where(orient, 1.0, -1.0)[:, None] * np.ones((1, 3))

    # 5. degenerate triangles copy the first good corner of the same welded vertex
    out[..., :3] = tangent
    out[..., 3] = w
    if degenerate.any():
        flat_weld = weld.reshape(-1)
        good_corner = np.repeat(good, 3)
        good_pos = np.nonzero(good_corner)[0]
        uniq, first = np.unique(flat_weld[good_pos], return_index=True)
        source = good_pos[first]
        lookup = np.full(n_weld, -1, np.int64)
        lookup[uniq] = source
        flat = out.reshape(-1, 4)
        bad = np.nonzero(~good_corner)[0]
        src = lookup[flat_weld[bad]]
        flat[bad] = np.float32([1.0, 0.0, 0.0, -1.0])  # mikktspace.c's default frame
        flat[bad[src >= 0]] = flat[src[src >= 0]]
    return out
