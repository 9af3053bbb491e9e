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

__all__ = ["rasterize_uvs"]

#: Candidate (triangle, texel) pairs examined at once (bounds the memory of a big bake).
_CHUNK = 1 << 22


def rasterize_uvs(corner_uvs, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Texel -> triangle for a UV layout.

    Parameters
    ----------
    corner_uvs : array_like
        (M, 3, 2) UVs of each triangle's corners (v up the image).
    width, height : int
        The bake's size in texels.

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
    ok = np.isfinite(area) & (np.abs(area) > 1e-12)
    x0 = np.clip(np.floor(px.min(1)) - 1, 0, width - 1).astype(np.int64)
    x1 = np.clip(np.ceil(px.max(1)) + 1, 0, width - 1).astype(np.int64)
    y0 = np.clip(np.floor(py.min(1)) - 1, 0, height - 1).astype(np.int64)
    y1 = np.clip(np.ceil(py.max(1)) + 1, 0, height - 1).astype(np.int64)
    inside_box = ok & (px.max(1) >= -1) & (px.min(1) <= width) & (py.max(1) >= -1) & \
        (py.min(1) <= height)
    bw = np.where(inside_box, x1 - x0 + 1, 0)
    bh = np.where(inside_box, y1 - y0 + 1, 0)
    counts = bw * bh
    n_texels = width * height
    none = np.int64(n_tri)
    best_centre = np.full(n_texels, none, np.int64)
    best_touch = np.full(n_texels, none, np.int64)
    orient = np.where(area > 0, 1.0, -1.0)
    # edge k (corner k -> k + 1) as e(x, y) = a x + b y + c, >= 0 inside; and half a texel
    # square along its normal, for the conservative test
    ex = px[:, [1, 2, 0]] - px
    ey = py[:, [1, 2, 0]] - py
    coef_a = -ey * orient[:, None]
    coef_b = ex * orient[:, None]
    coef_c = (ey * px - ex * py) * orient[:, None]
    grow = 0.5 * (np.abs(ex) + np.abs(ey))
    coef = [(coef_a[:, k], coef_b[:, k], coef_c[:, k], grow[:, k]) for k in range(3)]
    cum = np.cumsum(counts)
    start = 0
    while start < n_tri:
        base = cum[start - 1] if start else 0
        stop = int(np.searchsorted(cum, base + _CHUNK, side="right"))
        stop = max(stop, start + 1)
        sel = np.arange(start, stop)
        c = counts[sel]
        total = int(c.sum())
        if total:
            t = np.repeat(sel, c)
            local = np.arange(total) - np.repeat(np.cumsum(c) - c, c)
            width_t = np.repeat(bw[sel], c)
            row = local // width_t
            x = (np.repeat(x0[sel], c) + (local - row * width_t)).astype(np.float64)
            y = (np.repeat(y0[sel], c) + row).astype(np.float64)
            inside = np.ones(total, bool)
            touch = np.ones(total, bool)
            for a, b, cc, g in coef:
                e = np.repeat(a[sel], c) * x
                e += np.repeat(b[sel], c) * y
                e += np.repeat(cc[sel], c)
                inside &= e >= 0
                e += np.repeat(g[sel], c)
                touch &= e >= 0
            texel = (y * width + x).astype(np.int64)
            np.minimum.at(best_centre, texel[inside], t[inside])
            np.minimum.at(best_touch, texel[touch], t[touch])
        start = stop
    centre = best_centre < none
    tri = np.where(centre, best_centre, best_touch)
    tri = np.where(tri < none, tri, -1).astype(np.int32)
    return tri.reshape(height, width), centre.reshape(height, width)
