"""A bounding volume hierarchy over a triangle mesh: built and traversed in OpenCL.

The builder is binned SAH (surface area heuristic), one tree level per kernel launch, one work
item per node (``kernels/mesh/bvh_build.cl``; the host allocates the nodes of the next level):
each node's triangles are binned by centroid along the node's longest centroid axis into
:data:`SAH_BINS` bins (fewer for small nodes), the split between bins with the lowest
``area(L) * n(L) + area(R) * n(R)`` is taken, unless a leaf is cheaper (at most
:data:`MAX_LEAF` triangles), and the node's range of triangles is partitioned in place. The
traversal kernels (``kernels/bvh.h``) walk it with a stack, nearest child first, and test
triangles with Moller-Trumbore on both faces; a query returns the hit nearest to the ray's
origin on either side of it within ``[tmin, tmax]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..cl.constants import BVH_LEAF_ALWAYS as LEAF_ALWAYS
from ..cl.constants import BVH_MAX_LEAF as MAX_LEAF
from ..cl.constants import BVH_NODE_ROWS as NODE_ROWS
from ..cl.constants import BVH_SAH_BINS as SAH_BINS
from ..cl.runtime import get_runtime

__all__ = ["BVH", "LEAF_ALWAYS", "MAX_LEAF", "NODE_ROWS", "SAH_BINS", "build_bvh", "trace_rays"]




@dataclass(frozen=True, eq=False)
class BVH:
    """A built hierarchy: the arrays the kernels read (see ``kernels/bvh.h``)."""

    nodes: np.ndarray  #: float32 (n_nodes * NODE_ROWS, 4): 4-wide nodes, int bits in rows 6, 7
    tris: np.ndarray  #: float32 (n_tri * 3, 4): v0, e1, e2 in hierarchy order
    tri_index: np.ndarray  #: int32 (n_tri,): original triangle of each hierarchy slot
    depth: int  #: the deepest level of the binary tree it was collapsed from (root = 1)
    wide_depth: int  #: the deepest level of 4-wide nodes (root = 1)
    build_seconds: float

    @property
    def node_count(self) -> int:
        """4-wide nodes."""
        return self.nodes.shape[0] // NODE_ROWS

    @property
    def stack_define(self) -> str:
        """The ``BVH_STACK`` define the kernels need for this tree (at most three children
        wait per level; rounded up to 16s so that most trees share one program build)."""
        need = 3 * self.wide_depth + 1
        return f"BVH_STACK={max(16, -(-need // 16) * 16)}"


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


#: One node per work-group: nodes differ in size (PoCL gives each work-group to one thread, so
#: the top levels' few large nodes run in parallel); larger groups were no faster lower down.
_GROUP = 1


def _split_level(rt, kernel, rec_buf, tree: _Tree, ids, starts, counts):
    """Boxes, then leaves or binned-SAH splits (kernels/mesh/bvh_build.cl), for the nodes
    ``ids`` of one level; returns the children's (ids, starts, counts)."""
    k = len(ids)
    box = np.empty((k, 2, 4), np.float32)
    left = np.empty(k, np.int32)
    box_buf, left_buf = rt.output_buffer(box), rt.output_buffer(left)
    start_buf = rt.input_buffer(starts.astype(np.int32))
    count_buf = rt.input_buffer(counts.astype(np.int32))
    kernel.set_args(rec_buf, start_buf, count_buf, box_buf, left_buf, np.int32(k))
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (k,), (_GROUP,))
    rt.read_into(box, box_buf, wait_for=[event])
    rt.read_into(left, left_buf)
    tree.lo[ids] = box[:, 0, :3]
    tree.hi[ids] = box[:, 1, :3]
    leaf = left < 0
    tree.a[ids[leaf]] = starts[leaf]
    tree.n[ids[leaf]] = counts[leaf]
    inner = ~leaf
    m = int(inner.sum())
    first_child = tree.allocate(2 * m) + 2 * np.arange(m)
    tree.a[ids[inner]] = first_child
    tree.n[ids[inner]] = 0
    s, c, nl = starts[inner], counts[inner], left[inner].astype(np.int64)
    return (np.stack([first_child, first_child + 1], axis=1).reshape(-1),
            np.stack([s, s + nl], axis=1).reshape(-1),
            np.stack([nl, c - nl], axis=1).reshape(-1))


def _collapse(tree: _Tree) -> tuple[np.ndarray, int]:
    """The 4-wide nodes of a binary tree: each takes its binary node's grandchildren (a child
    that is a leaf stays a child). Returns (nodes (n, NODE_ROWS, 4) float32, levels).

    Per lane: count > 0: a leaf of ``count`` triangles from ``child``; count == 0: the 4-wide
    node ``child``; count < 0: no child (an empty box, minimum +inf, maximum -inf)."""
    a, n = tree.a[:tree.size], tree.n[:tree.size]
    if n[0] > 0:  # the root is a leaf: one node, one lane
        slots = np.array([[0, -1, -1, -1]])
    else:
        child = a[[0]][:, None] + np.arange(2)
        slots = None
    blocks, levels, next_id = [], 0, 1
    while True:
        if slots is None:  # the grandchildren of the binary nodes `frontier`
            leaf = n[child] > 0
            grand = a[child][:, :, None] + np.arange(2)  # (k, 2, 2)
            alone = np.stack([child, np.full_like(child, -1)], -1)
            slots = np.where(leaf[:, :, None], alone, grand).reshape(-1, 4)
        levels += 1
        valid = slots >= 0
        ids = np.where(valid, slots, 0)
        inner = valid & (n[ids] == 0)
        wide_id = np.full(slots.shape, -1, np.int64)
        wide_id[inner] = next_id + np.arange(int(inner.sum()))  # row-major: the next block
        next_id += int(inner.sum())
        block = np.zeros((len(slots), NODE_ROWS, 4), np.float32)
        block[:, 0:3] = np.where(valid[:, None, :], tree.lo[ids].transpose(0, 2, 1), np.inf)
        block[:, 3:6] = np.where(valid[:, None, :], tree.hi[ids].transpose(0, 2, 1), -np.inf)
        block[:, 6] = np.where(inner, wide_id, np.where(valid, a[ids], -1)).astype(
            np.int32).view(np.float32)
        block[:, 7] = np.where(inner, 0, np.where(valid, n[ids], -1)).astype(
            np.int32).view(np.float32)
        blocks.append(block)
        if not inner.any():
            break
        child = a[slots[inner]][:, None] + np.arange(2)
        slots = None
    return np.concatenate(blocks), levels


def build_bvh(positions, triangles, *, device=None) -> BVH:
    """Build a binned-SAH hierarchy over ``positions[triangles]``.

    Parameters
    ----------
    positions : array_like
        (N, 3) vertex positions.
    triangles : array_like
        (M, 3) integer vertex indices, M >= 1.
    device : optional
        The OpenCL device that builds it (see :func:`heightnorm.list_devices`); the hierarchy
        is plain arrays, usable on any device.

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
    n_tri = len(tri)
    rec = np.zeros((n_tri, 2, 4), np.float32)
    np.minimum(np.minimum(v[:, 0], v[:, 1]), v[:, 2], out=rec[:, 0, :3])
    np.maximum(np.maximum(v[:, 0], v[:, 1]), v[:, 2], out=rec[:, 1, :3])
    rec[:, 0, 3] = np.arange(n_tri, dtype=np.int32).view(np.float32)
    rt = get_runtime(device)
    kernel = rt.kernel("mesh/bvh_build", "bvh_split")
    rec_buf = rt.output_buffer(rec, device_reads=True)
    if not rt.zero_copy:
        cl.enqueue_copy(rt.queue, rec_buf, rec)
    tree = _Tree()
    level = (np.array([0]), np.array([0]), np.array([n_tri]))  # node ids, starts, counts
    depth = 0
    while len(level[0]):
        depth += 1
        level = _split_level(rt, kernel, rec_buf, tree, *level)
    rt.read_into(rec, rec_buf)
    order = rec[:, 0, 3].copy().view(np.int32)
    nodes, wide_depth = _collapse(tree)
    vo = v[order]
    tris = np.zeros((n_tri, 3, 4), np.float32)
    tris[:, 0, :3] = vo[:, 0]
    tris[:, 1, :3] = vo[:, 1] - vo[:, 0]
    tris[:, 2, :3] = vo[:, 2] - vo[:, 0]
    return BVH(nodes.reshape(-1, 4), tris.reshape(-1, 4), order, depth, wide_depth,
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
