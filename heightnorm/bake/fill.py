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
    """``mask`` grown by ``steps`` texels (8-connected): every texel within ``steps`` texels
    of it along both axes (a square, as ``steps`` 3x3 dilations give).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.bake.fill import dilate_mask
    >>> dilate_mask(np.eye(1, 5, 2, dtype=bool), 1).astype(int).tolist()
    [[0, 1, 1, 1, 0]]
    """
    steps = int(steps)
    if steps <= 0 or not mask.any():
        return mask.copy()
    # imported here: scipy.ndimage costs ~0.2 s, and importing heightnorm should not pay it
    from scipy.ndimage import maximum_filter1d
    size = 2 * steps + 1
    out = maximum_filter1d(mask.view(np.uint8), size, axis=0, mode="constant", cval=0)
    out = maximum_filter1d(out, size, axis=1, mode="constant", cval=0)
    return out.view(bool)


def _front_means(values, known, ys, xs):
    """The mean of each texel's known 8-neighbours (float64 sums, as in values' dtype)."""
    h, w = known.shape
    total = np.zeros((len(ys), values.shape[2]), np.float64)
    count = np.zeros(len(ys), np.float64)
    for dy, dx in _NEIGHBOURS:
        ny, nx = ys + dy, xs + dx
        inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        ny, nx = np.clip(ny, 0, h - 1), np.clip(nx, 0, w - 1)
        use = inside & known[ny, nx]
        total += np.where(use[:, None], values[ny, nx], 0.0)
        count += use
    return (total / count[:, None]).astype(values.dtype)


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
    # the first front from the whole known mask; later ones only border the last front (a
    # known texel's other empty neighbours were filled by earlier fronts)
    ys, xs = np.nonzero(dilate_mask(known, 1) & todo)
    while len(ys):
        values[ys, xs] = _front_means(values, known, ys, xs)
        known[ys, xs] = True
        todo[ys, xs] = False
        ny = (ys[:, None] + np.array([dy for dy, _ in _NEIGHBOURS])).ravel()
        nx = (xs[:, None] + np.array([dx for _, dx in _NEIGHBOURS])).ravel()
        inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        flat = np.unique(ny[inside] * w + nx[inside])
        flat = flat[todo.reshape(-1)[flat]]
        ys, xs = flat // w, flat % w
    return known
