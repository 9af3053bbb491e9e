"""UV rasterisation of a low-poly mesh: which triangle each texel of the bake belongs to.

Texel (x, y) (row y from the top) has its centre at ``u = (x + 0.5) / W``,
``v = 1 - (y + 0.5) / H``. A texel whose centre lies inside (or on the edge of) a triangle's
UV image belongs to the lowest-numbered such triangle, so overlapping charts bake the same way
every time. Texels that a triangle only touches (the conservative pass: the texel square meets
the triangle's edges grown by half a texel) and whose centre no triangle covers belong to the
lowest-numbered triangle touching them; the kernel then samples the triangle's point nearest
the sample, so thin triangles and chart borders leave no gaps.
"""

from __future__ import annotations

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime

__all__ = ["rasterize_uvs"]


def rasterize_uvs(corner_uvs, width: int, height: int, *,
                  device=None) -> tuple[np.ndarray, np.ndarray]:
    """Texel -> triangle for a UV layout.

    Parameters
    ----------
    corner_uvs : array_like
        (M, 3, 2) UVs of each triangle's corners (v up the image).
    width, height : int
        The bake's size in texels.
    device : optional
        The OpenCL device that rasterises (``kernels/bake/raster.cl``).

    Returns
    -------
    triangle : ndarray
        int32 (height, width): the triangle of each texel, -1 where none.
    centre : ndarray
        bool (height, width): True where the texel's centre is inside that triangle (False for
        texels from the conservative pass only).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.bake.raster import rasterize_uvs
    >>> tri, centre = rasterize_uvs([[[0, 0], [1, 0], [0, 1]]], 4, 4)
    >>> (tri >= 0).astype(int)  # centres inside, and the texels the diagonal edge touches
    array([[1, 1, 0, 0],
           [1, 1, 1, 0],
           [1, 1, 1, 1],
           [1, 1, 1, 1]])
    >>> centre.astype(int)  # centres on the edge count as inside
    array([[1, 0, 0, 0],
           [1, 1, 0, 0],
           [1, 1, 1, 0],
           [1, 1, 1, 1]])
    """
    uv = np.asarray(corner_uvs, dtype=np.float64).reshape(-1, 3, 2)
    n_tri = len(uv)
    # texel-centre coordinates: texel (x, y) is at (x, y)
    px = uv[..., 0] * width - 0.5
    py = (1.0 - uv[..., 1]) * height - 0.5
    area = ((px[:, 1] - px[:, 0]) * (py[:, 2] - py[:, 0])
            - (py[:, 1] - py[:, 0]) * (px[:, 2] - px[:, 0]))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(area) & (np.abs(area) > 1e-12)
        ok &= (px.max(1) >= -1) & (px.min(1) <= width) & (py.max(1) >= -1) & \
            (py.min(1) <= height)
    px, py = np.where(ok[:, None], px, 0.0), np.where(ok[:, None], py, 0.0)
    box = np.empty((n_tri, 4), np.int32)
    box[:, 0] = np.clip(np.floor(px.min(1)) - 1, 0, width - 1)
    box[:, 1] = np.clip(np.floor(py.min(1)) - 1, 0, height - 1)
    box[:, 2] = np.where(ok, np.clip(np.ceil(px.max(1)) + 1, 0, width - 1), -1)
    box[:, 3] = np.clip(np.ceil(py.max(1)) + 1, 0, height - 1)
    orient = np.where(area > 0, 1.0, -1.0)
    # edge k (corner k -> k + 1) as e(x, y) = a x + b y + c, >= 0 inside, taken relative to
    # the box's corner (small numbers for the kernel's float32); grow: half a texel square
    # along the edge's normal, for the conservative test
    ex = px[:, [1, 2, 0]] - px
    ey = py[:, [1, 2, 0]] - py
    coef_a = -ey * orient[:, None]
    coef_b = ex * orient[:, None]
    coef_c = (ey * px - ex * py) * orient[:, None]
    coef_c += coef_a * box[:, 0, None] + coef_b * box[:, 1, None]
    edge = np.stack([coef_a, coef_b, coef_c, 0.5 * (np.abs(ex) + np.abs(ey))], -1)
    edge = np.ascontiguousarray(edge, np.float32)  # (n_tri, 3 edges, 4)
    none = np.int32(n_tri)
    best_centre = np.full(width * height, none, np.int32)
    best_touch = np.full(width * height, none, np.int32)
    if n_tri:
        rt = get_runtime(device)
        kernel = rt.kernel("bake/raster", "raster_uvs")
        bufs = [rt.input_buffer(box), rt.input_buffer(edge)]
        outs = [rt.output_buffer(a, device_reads=True) for a in (best_centre, best_touch)]
        if not rt.zero_copy:
            for a, buf in zip((best_centre, best_touch), outs, strict=True):
                cl.enqueue_copy(rt.queue, buf, a)
        kernel.set_args(*bufs, np.int32(n_tri), np.int32(width), *outs)
        group = 1  # triangles differ in size: one per work-group balances the threads
        event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (n_tri,), (group,))
        for a, buf in zip((best_centre, best_touch), outs, strict=True):
            rt.read_into(a, buf, wait_for=[event])
    centre = best_centre < none
    tri = np.where(centre, best_centre, best_touch)
    tri = np.where(tri < none, tri, -1).astype(np.int32)
    return tri.reshape(height, width), centre.reshape(height, width)
