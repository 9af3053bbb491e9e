"""Horizontal bands of an image file with the halo rows their pixels depend on."""

from __future__ import annotations

import numpy as np

from ..formats.images import ImageReader

__all__ = ["band_rows"]


def band_rows(reader: ImageReader, y0: int, y1: int, halo: int, edge: str,
               cache: dict[int, np.ndarray]) -> tuple[np.ndarray, int]:
    """The rows a band ``[y0, y1)`` needs, and how many of them lie above ``y0``.

    Inside the image the band gets ``halo`` real rows above and below. At the image's top and
    bottom, ``wrap`` continues with the rows of the other end (wrapping commutes with every
    stage, so the result is exact), while ``clamp`` and ``mirror`` bands simply end there and
    the kernels apply the edge rule themselves, as for the whole image (a padded copy would not
    be exact once a blur runs before the derivative). Rows near the top and bottom are cached,
    so wrap reads the far end once.
    """
    height = reader.height
    if edge == "wrap":
        index = np.mod(np.arange(y0 - halo, y1 + halo), height)
        above = halo
    else:
        index = np.arange(max(0, y0 - halo), min(height, y1 + halo))
        above = y0 - index[0]
    lo, hi = max(0, y0 - halo), min(height, y1 + halo)
    window = reader.read_rows(lo, hi)
    for i in range(lo, hi):
        if i < halo or i >= height - halo:
            cache[i] = window[i - lo]
    rows = []
    for i in index.tolist():
        if lo <= i < hi:
            rows.append(window[i - lo])
        else:
            if i not in cache:
                cache[i] = reader.read_rows(i, i + 1)[0]
            rows.append(cache[i])
    return np.stack(rows), above
