"""Filling baked maps: ray misses inside the charts, and the margin that grows each chart.

Texels are filled front by front: every empty texel that is to be filled and has a known
8-neighbour takes the mean of its known neighbours, then becomes known for the next front.
Known texels are never changed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dilate_mask", "fill_fronts"]

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def dilate_mask(mask: np.ndarray, steps: int) -> np.ndarray:
    """``mask`` grown by ``steps`` texels (8-connected)."""
    out = mask.copy()
    for _ in range(int(steps)):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        row = grown.copy()
        row[:, 1:] |= grown[:, :-1]
        row[:, :-1] |= grown[:, 1:]
        if np.array_equal(row, out):
            break
        out = row
    return out


def fill_fronts(values: np.ndarray, known: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Fill the texels of ``target`` that are not ``known``, front by front, in place.

    Parameters
    ----------
    values : ndarray
        (H, W, C) float32, modified in place where filled.
    known : ndarray
        bool (H, W): texels with a value (never changed).
    target : ndarray
        bool (H, W): texels that may be filled (those not reachable from known ones stay).

    Returns
    -------
    ndarray
        bool (H, W): the texels known at the end.

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.bake.fill import fill_fronts
    >>> v = np.zeros((1, 4, 1), np.float32); v[0, 0] = 2.0
    >>> known = np.array([[True, False, False, False]])
    >>> bool(fill_fronts(v, known, np.ones((1, 4), bool)).all()), v[0, :, 0].tolist()
    (True, [2.0, 2.0, 2.0, 2.0])
    """
    h, w = known.shape
    known = known.copy()
    todo = target & ~known
    while todo.any():
        near = dilate_mask(known, 1) & todo
        ys, xs = np.nonzero(near)
        if not len(ys):
            break
        total = np.zeros((len(ys), values.shape[2]), np.float64)
        count = np.zeros(len(ys), np.float64)
        for dy, dx in _NEIGHBOURS:
            ny, nx = ys + dy, xs + dx
            inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
            ny, nx = np.clip(ny, 0, h - 1), np.clip(nx, 0, w - 1)
            use = inside & known[ny, nx]
            total += np.where(use[:, None], values[ny, nx], 0.0)
            count += use
        values[ys, xs] = (total / count[:, None]).astype(values.dtype)
        known[ys, xs] = True
        todo[ys, xs] = False
    return known
