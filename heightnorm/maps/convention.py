"""Is a normal map OpenGL (Y+) or DirectX (Y-)? The curl-sign test, at several scales.

A normal map made from a height is a gradient field: with ``p = -n_x / n_z`` and
``q = n_y / n_z`` read as OpenGL, ``dp/drow = dq/dcolumn`` (the curl is zero). Flipping green
negates ``q``, so the sign of the correlation between the two mixed derivatives tells the
conventions apart. It detects parity only: a map with x flipped looks like a DirectX map, and
one with both flipped is an OpenGL map of the inverted height. Surfaces with no mixed
derivative (``h = f(x) + g(y)``: planks, stripes) and normal maps that are not gradients of
anything (noise) give no signal.

The correlation is measured on the map and on 2x2-averaged copies (8-bit rounding noise
dominates the mixed derivatives at full resolution on gentle maps); pixels where both mixed
derivatives are zero (flat areas, exact stripes) and pixels steeper than :data:`_MAX_SLOPE` are
left out, and the largest mixed derivatives are clipped (winsorised). The scale with the most
significant correlation (largest ``z = |r| sqrt(n)``) decides; below :data:`MIN_Z_SCORE` or
:data:`MIN_CORRELATION` there is no signal. The confidence is ``|r| min(1, z / MIN_Z_SCORE)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .convert import check_normal_array
from .integrate import slopes_from_normals

__all__ = ["ConventionGuess", "detect_convention"]

#: A correlation this many standard errors from zero counts as a signal...
MIN_Z_SCORE = 6.0
#: ... if it is also at least this strong.
MIN_CORRELATION = 0.2
#: Coarsest level: stop halving below this many pixels on the short side.
_MIN_SIDE = 8
_LEVELS = 5
#: Slopes steeper than this (n_z below ~0.05) are left out: there the slope n_x / n_z is
#: mostly the map's rounding or compression error (two-channel maps rebuild z from x and y, so
#: BC5's error in x and y moves z most where it is small), and a few such pixels decided the
#: correlation (an 8-bit gravel map at strength 8 after BC5: 0.01 instead of 0.90).
_MAX_SLOPE = 20.0
#: Mixed derivatives are clipped at this percentile of their magnitudes.
_WINSOR_PERCENTILE = 99.0


class ConventionGuess(NamedTuple):
    """Result of :func:`detect_convention`."""

    #: "opengl", "directx", or None when the map carries no signal.
    convention: str | None
    #: Strength of the signal in [0, 1]: the absolute correlation between the mixed
    #: derivatives at the deciding scale (near 0 when ``convention`` is None).
    confidence: float


def _quads(v: np.ndarray) -> tuple[np.ndarray, ...]:
    """The four pixels of each 2x2 block (an odd last row or column dropped)."""
    v = v[:(v.shape[0] // 2) * 2, :(v.shape[1] // 2) * 2]
    return v[0::2, 0::2], v[1::2, 0::2], v[0::2, 1::2], v[1::2, 1::2]


def _halve(v: np.ndarray) -> np.ndarray:
    a, b, c, d = _quads(v)
    return 0.25 * (a + b + c + d)


def _halve_valid(v: np.ndarray) -> np.ndarray:
    a, b, c, d = _quads(v)
    return a & b & c & d


def _mixed_correlation(p: np.ndarray, q: np.ndarray, valid: np.ndarray) -> tuple[float, int]:
    """corr(dp/drow, dq/dcolumn) over pixels where either is non-zero and every slope involved
    is ``valid``, each winsorised at its :data:`_WINSOR_PERCENTILE` of magnitudes; and the
    number of pixels."""
    a = 0.5 * (p[2:, 1:-1] - p[:-2, 1:-1])
    b = 0.5 * (q[1:-1, 2:] - q[1:-1, :-2])
    keep = ((np.abs(a) + np.abs(b)) > 1e-12) & valid[2:, 1:-1] & valid[:-2, 1:-1] \
        & valid[1:-1, 2:] & valid[1:-1, :-2]
    a, b = a[keep], b[keep]
    n = a.size
    if n < 16:
        return 0.0, n
    for v in (a, b):  # a few large slopes (steep or badly compressed pixels) must not decide
        limit = np.percentile(np.abs(v), _WINSOR_PERCENTILE)
        if limit > 0:  # (a mostly-zero derivative keeps its few values)
            np.clip(v, -limit, limit, out=v)
    saa, sbb = float(np.dot(a, a)), float(np.dot(b, b))
    if saa == 0 or sbb == 0:
        return 0.0, n
    return float(np.dot(a, b)) / math.sqrt(saa * sbb), n


def detect_convention(normal_map, *, float_encoding: str = "unit",
                      device=None) -> ConventionGuess:
    """Guess whether a normal map is OpenGL (Y+) or DirectX (Y-) from its curl.

    Parameters
    ----------
    normal_map : ndarray
        (H, W, 2|3|4) uint8/uint16 packed map, or float unit vectors (packed [0, 1] floats
        with ``float_encoding="packed"``); at least 8x8.
    float_encoding : {"unit", "packed"}
        How float arrays are read.
    device : pyopencl.Device or str, optional
        OpenCL device for decoding the map into slopes.

    Returns
    -------
    ConventionGuess
        ``(convention, confidence)``: "opengl", "directx" or None (no signal), and the signal's
        strength in [0, 1].

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> y, x = np.mgrid[0:64, 0:64] * (2 * np.pi / 64)
    >>> n = heightnorm.normal_map((0.5 + 0.2 * np.sin(x + y) * np.sin(2 * x)).astype(np.float32))
    >>> heightnorm.detect_convention(n).convention
    'opengl'
    >>> heightnorm.detect_convention(heightnorm.flip_green(n)).convention
    'directx'
    """
    normal_map = check_normal_array(normal_map, "normal_map")
    if min(normal_map.shape[:2]) < _MIN_SIDE:
        raise ValueError(f"normal_map must be at least {_MIN_SIDE}x{_MIN_SIDE} pixels, not "
                         f"{normal_map.shape[1]}x{normal_map.shape[0]}")
    # strength 1, OpenGL: p = -n_x / n_z, q = n_y / n_z (on the device)
    p, q = slopes_from_normals(normal_map, strength=1.0, float_encoding=float_encoding,
                               device=device)
    p, q = p.astype(np.float64), q.astype(np.float64)
    valid = np.hypot(p, q) < _MAX_SLOPE
    best_z, best_r = 0.0, 0.0
    for _ in range(_LEVELS):
        r, n = _mixed_correlation(p, q, valid)
        z = r * math.sqrt(max(n - 2, 0))
        if abs(z) > abs(best_z):
            best_z, best_r = z, r
        if min(p.shape) // 2 < _MIN_SIDE:
            break
        p, q, valid = _halve(p), _halve(q), _halve_valid(valid)
    # an insignificant correlation (few samples at a coarse scale) is no signal: scale it down
    confidence = float(min(1.0, abs(best_r) * min(1.0, abs(best_z) / MIN_Z_SCORE)))
    if abs(best_z) < MIN_Z_SCORE or confidence < MIN_CORRELATION:
        return ConventionGuess(None, confidence)
    return ConventionGuess("opengl" if best_r > 0 else "directx", confidence)
