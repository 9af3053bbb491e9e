"""A bounding volume hierarchy over a triangle mesh: built on the host, traversed in OpenCL.

The builder is binned SAH (surface area heuristic) in numpy, one tree level at a time for all
the nodes of that level together: each node's triangles are binned by centroid along the
node's longest centroid axis into :data:`SAH_BINS` bins, and the split between bins with the
lowest ``area(L) * n(L) + area(R) * n(R)`` is taken, unless a leaf is cheaper (at most
:data:`MAX_LEAF` triangles). The kernels (``kernels/bvh.h``) walk it with a stack, nearest
child first, and test triangles with Moller-Trumbore on both faces; a query returns the hit
nearest to the ray's origin on either side of it within ``[tmin, tmax]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime

__all__ = ["BVH", "MAX_LEAF", "SAH_BINS", "build_bvh", "trace_rays"]

#: Centroid bins per node and axis in the SAH build.
SAH_BINS = 16
#: Nodes of at most this many triangles become leaves when the SAH says so; at most
#: ``LEAF_ALWAYS`` triangles always do.
MAX_LEAF = 8
LEAF_ALWAYS = 4
#: Cost of visiting a node relative to one triangle test, in the SAH.
TRAVERSAL_COST = 1.0


@dataclass(frozen=True, eq=False)
class BVH:
    """A built hierarchy: the arrays the kernels read (see ``kernels/bvh.h``)."""

    nodes: np.ndarray  #: float32 (n_nodes * 2, 4); int bits in w
    tris: np.ndarray  #: float32 (n_tri * 3, 4): v0, e1, e2 in hierarchy order
    tri_index: np.ndarray  #: int32 (n_tri,): original triangle of each hierarchy slot
    depth: int  #: the deepest level (root = 1)
    build_seconds: float

    @property
    def node_count(self) -> int:
        return self.nodes.shape[0] // 2

    @property
    def stack_define(self) -> str:
        """The ``BVH_STACK`` define the kernels need for this tree (rounded up to 16s so that
        most trees share one program build)."""
        return f"BVH_STACK={max(16, -(-(self.depth + 1) // 16) * 16)}"


def _area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(hi - lo, 0.0)
    return 2.0 * (d[..., 0] * d[..., 1] + d[..., 1] * d[..., 2] + d[..., 2] * d[..., 0])



#: (exclusive lower, inclusive upper) triangle counts and the SAH bins nodes of that size get:
#: fewer bins for small nodes keep the per-level arrays small without hurting the tree much.
_BIN_CLASSES = ((0, 32, 4), (32, 256, 8), (256, 1 << 62, SAH_BINS))


class _Tree:
    """Growing node arrays of a build: box, first child or first triangle, triangle count."""

    def __init__(self):
        self.size = 1
        self.lo = np.zeros((1, 3), np.float32)
        self.hi = np.zeros((1, 3), np.float32)
        self.a = np.zeros(1, np.int64)
        self.n = np.zeros(1, np.int64)

    def allocate(self, count: int) -> int:
        first = self.size
        self.size += count
        if self.size > len(self.a):
            grow = max(self.size, 2 * len(self.a))
            for name, shape in (("lo", (grow, 3)), ("hi", (grow, 3)), ("a", grow), ("n", grow)):
                old = getattr(self, name)
                new = np.zeros(shape, old.dtype)
                new[:len(old)] = old
                setattr(self, name, new)
        return first


def _split_level(tree, order, data, ids, starts, counts, n_bins):
    """Box, then leaf or binned-SAH split, for the nodes ``ids`` of one level (all at once).

    ``data`` holds per triangle ``[lo, -hi, centre, -centre]`` (12 float32), so that one
    minimum reduction gives a box and the centroids' bounds together. Rewrites the nodes'
    ranges of ``order`` (binned order) and returns the children's (ids, starts, counts)."""
    k = len(ids)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    seg = np.repeat(np.arange(k), counts)
    pos_in_order = np.repeat(starts - offsets, counts) + np.arange(seg.size)
    t = order[pos_in_order]
    d = data[t]
    bounds = np.minimum.reduceat(d, offsets, axis=0)  # (k, 12)
    b_lo, b_hi = bounds[:, 0:3], -bounds[:, 3:6]
    c_lo, c_hi = bounds[:, 6:9], -bounds[:, 9:12]
    tree.lo[ids] = b_lo
    tree.hi[ids] = b_hi
    extent = c_hi - c_lo
    axis = np.argmax(extent, axis=1)
    rows = np.arange(k)
    ext = extent[rows, axis]
    axis_t = axis[seg]
    c_axis = np.take_along_axis(d, (6 + axis_t)[:, None], axis=1)[:, 0]
    origin = c_lo[rows, axis][seg]
    scale = np.where(ext > 0, n_bins / np.where(ext > 0, ext, 1), 0.0).astype(np.float32)
    bins = np.minimum(((c_axis - origin) * scale[seg]).astype(np.int64), n_bins - 1)
    np.maximum(bins, 0, out=bins)
    key = seg * n_bins + bins
    perm = np.argsort(key, kind="stable")
    t, key = t[perm], key[perm]
    boxes = d[perm, :6]
    bin_count = np.bincount(key, minlength=k * n_bins).reshape(k, n_bins)
    flat_count = bin_count.reshape(-1)
    filled = np.nonzero(flat_count)[0]
    bin_starts = np.concatenate([[0], np.cumsum(flat_count)[:-1]])[filled]
    bin_box = np.full((k * n_bins, 6), np.inf, np.float32)
    bin_box[filled] = np.minimum.reduceat(boxes, bin_starts, axis=0)
    bin_box = bin_box.reshape(k, n_bins, 6)
    left = np.minimum.accumulate(bin_box, axis=1)[:, :-1]
    right = np.minimum.accumulate(bin_box[:, ::-1], axis=1)[:, ::-1][:, 1:]
    n_left = np.cumsum(bin_count, axis=1)[:, :-1]
    n_right = counts[:, None] - n_left
    cost = (_area(left[..., :3], -left[..., 3:]) * n_left
            + _area(right[..., :3], -right[..., 3:]) * n_right)
    cost = np.where((n_left > 0) & (n_right > 0), cost, np.inf)
    split = np.argmin(cost, axis=1)
    node_area = np.maximum(_area(b_lo, b_hi), 1e-30)
    split_cost = TRAVERSAL_COST + cost[rows, split] / node_area
    n_split_left = n_left[rows, split]
    no_split = ~np.isfinite(split_cost)  # all centroids in one bin: halve by count
    n_split_left = np.where(no_split, counts // 2, n_split_left)
    leaf = (counts <= LEAF_ALWAYS) | ((counts <= MAX_LEAF) & (split_cost >= counts))
    order[pos_in_order] = t
    tree.a[ids[leaf]] = starts[leaf]
    tree.n[ids[leaf]] = counts[leaf]
    inner = ~leaf
    m = int(inner.sum())
    first_child = tree.allocate(2 * m) + 2 * np.arange(m)
    tree.a[ids[inner]] = first_child
    tree.n[ids[inner]] = 0
    s, c, nl = starts[inner], counts[inner], n_split_left[inner]
    return (np.stack([first_child, first_child + 1], axis=1).reshape(-1),
            np.stack([s, s + nl], axis=1).reshape(-1),
            np.stack([nl, c - nl], axis=1).reshape(-1))


def build_bvh(positions, triangles) -> BVH:
    """Build a binned-SAH hierarchy over ``positions[triangles]``.

    Parameters
    ----------
    positions : array_like
        (N, 3) vertex positions.
    triangles : array_like
        (M, 3) integer vertex indices, M >= 1.

    Returns
    -------
    BVH

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.mesh.bvh import build_bvh
    >>> bvh = build_bvh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> bvh.node_count, bvh.tri_index.tolist()
    (1, [0])
    """
    start_time = time.perf_counter()
    p = np.asarray(positions, dtype=np.float32).reshape(-1, 3)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        raise ValueError("triangles is empty: a hierarchy needs at least one triangle")
    if tri.min() < 0 or tri.max() >= len(p):
        raise ValueError(f"triangles must index vertices 0..{len(p) - 1}")
    if not np.isfinite(p).all():
        raise ValueError("positions contains NaN or infinite values")
    v = p[tri]  # (M, 3, 3)
    tri_lo = v.min(axis=1)
    tri_hi = v.max(axis=1)
    centre = (tri_lo + tri_hi) * np.float32(0.5)
    n_tri = len(tri)
    order = np.arange(n_tri, dtype=np.int64)
    data = np.concatenate([tri_lo, -tri_hi, centre, -centre], axis=1)
    tree = _Tree()
    level = (np.array([0]), np.array([0]), np.array([n_tri]))  # node ids, starts, counts
    depth = 0
    while len(level[0]):
        depth += 1
        ids, starts, counts = level
        children = []
        for low, high, n_bins in _BIN_CLASSES:
            pick = (counts > low) & (counts <= high)
            if pick.any():
                children.append(_split_level(tree, order, data, ids[pick], starts[pick],
                                             counts[pick], n_bins))
        level = tuple(np.concatenate(parts) for parts in zip(*children, strict=True))
    n_nodes = tree.size
    all_lo, all_hi, all_a, all_n = tree.lo, tree.hi, tree.a, tree.n
    nodes = np.empty((n_nodes, 2, 4), np.float32)
    nodes[:, 0, :3] = all_lo[:n_nodes]
    nodes[:, 1, :3] = all_hi[:n_nodes]
    nodes[:, 0, 3] = all_a[:n_nodes].astype(np.int32).view(np.float32)
    nodes[:, 1, 3] = all_n[:n_nodes].astype(np.int32).view(np.float32)
    vo = v[order]
    tris = np.zeros((n_tri, 3, 4), np.float32)
    tris[:, 0, :3] = vo[:, 0]
    tris[:, 1, :3] = vo[:, 1] - vo[:, 0]
    tris[:, 2, :3] = vo[:, 2] - vo[:, 0]
    return BVH(nodes.reshape(-1, 4), tris.reshape(-1, 4), order.astype(np.int32), depth,
               time.perf_counter() - start_time)


def trace_rays(bvh: BVH, origins, directions, *, tmin=0.0, tmax=np.inf, device=None):
    """Nearest hits of rays against a hierarchy, on the OpenCL device.

    Parameters
    ----------
    bvh : BVH
        From :func:`build_bvh`.
    origins, directions : array_like
        (R, 3) ray origins and directions (any length; t is in units of the direction's).
    tmin, tmax : float or array_like
        The window of t searched, per ray or for all; tmin may be negative: the hit nearest the
        origin on either side (smallest ``|t|``) is returned.
    device : optional
        An OpenCL device or spec string (see :func:`heightnorm.list_devices`).

    Returns
    -------
    t : ndarray
        float32 (R,), the hit distance (0 on a miss).
    tri : ndarray
        int32 (R,), the original triangle index, -1 on a miss.
    uv : ndarray
        float32 (R, 2), the barycentrics (u, v) of the hit: the point is
        ``(1 - u - v) * p0 + u * p1 + v * p2``.

    Examples
    --------
    >>> from heightnorm.mesh.bvh import build_bvh, trace_rays
    >>> bvh = build_bvh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> t, tri, uv = trace_rays(bvh, [[0.25, 0.25, 1]], [[0, 0, -1]])
    >>> float(t[0]), int(tri[0])
    (1.0, 0)
    """
    o = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
    d = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
    if o.shape != d.shape:
        raise ValueError(f"origins and directions must have the same shape, not {o.shape} "
                         f"and {d.shape}")
    n = len(o)
    windows = np.empty((n, 2), np.float32)
    windows[:, 0] = np.broadcast_to(np.asarray(tmin, np.float32), (n,))
    windows[:, 1] = np.broadcast_to(np.asarray(tmax, np.float32), (n,))
    t_out = np.zeros(n, np.float32)
    tri_out = np.full(n, -1, np.int32)
    uv_out = np.zeros((n, 2), np.float32)
    if n == 0:
        return t_out, tri_out, uv_out
    rt = get_runtime(device)
    o4 = np.zeros((n, 4), np.float32)
    o4[:, :3] = o
    d4 = np.zeros((n, 4), np.float32)
    d4[:, :3] = d
    kernel = rt.kernel("mesh/bvh", "bvh_trace", (bvh.stack_define,))
    bufs = [rt.input_buffer(a) for a in (bvh.nodes, bvh.tris, bvh.tri_index, o4, d4, windows)]
    outs = [rt.output_buffer(a) for a in (t_out, uv_out, tri_out)]
    kernel.set_args(*bufs, *outs)
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (n,), None)
    for arr, buf in zip((t_out, uv_out, tri_out), outs, strict=True):
        rt.read_into(arr, buf, wait_for=[event])
    return t_out, tri_out, uv_out
