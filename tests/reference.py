"""Independent float64 numpy references for heightnorm's kernels (test oracles)."""

from __future__ import annotations

import numpy as np

PAD_MODES = {"wrap": "wrap", "clamp": "edge", "mirror": "reflect"}  # numpy.pad names

# (smoothing, derivative, normaliser) per filter; correlation weights over offsets -r..r.
FILTER_WEIGHTS = {
    "central": ([1.0], [-1.0, 0.0, 1.0], 2.0),
    "sobel3": ([1.0, 2.0, 1.0], [-1.0, 0.0, 1.0], 8.0),
    "scharr3": ([3.0, 10.0, 3.0], [-1.0, 0.0, 1.0], 32.0),
    "prewitt3": ([1.0, 1.0, 1.0], [-1.0, 0.0, 1.0], 6.0),
    "sobel5": ([1.0, 4.0, 6.0, 4.0, 1.0], [-1.0, -2.0, 0.0, 2.0, 1.0], 128.0),
    "prewitt5": ([1.0, 1.0, 1.0, 1.0, 1.0], [-2.0, -1.0, 0.0, 1.0, 2.0], 50.0),
}


def pad(h: np.ndarray, r: int, edge: str) -> np.ndarray:
    """Pad by r on every side with the edge rule (repeatedly, for images smaller than r)."""
    out = np.asarray(h, np.float64)
    for _ in range(r):  # one pixel at a time so wrap/reflect work for tiny images too
        if edge == "mirror" and min(out.shape) == 1:
            out = np.pad(out, 1, mode="edge")
        else:
            out = np.pad(out, 1, mode=PAD_MODES[edge])
    return out


def pad_exact(h: np.ndarray, r: int, edge: str) -> np.ndarray:
    """Pad with explicit index maps (handles any size, like kernels/common.h's edge_index)."""
    h = np.asarray(h, np.float64)
    rows = edge_indices(np.arange(-r, h.shape[0] + r), h.shape[0], edge)
    cols = edge_indices(np.arange(-r, h.shape[1] + r), h.shape[1], edge)
    return h[np.ix_(rows, cols)]


def edge_indices(i: np.ndarray, n: int, edge: str) -> np.ndarray:
    if edge == "wrap":
        return np.mod(i, n)
    if edge == "clamp":
        return np.clip(i, 0, n - 1)
    if n == 1:
        return np.zeros_like(i)
    p = 2 * (n - 1)
    m = np.mod(i, p)
    return np.where(m >= n, p - m, m)


def slopes(h: np.ndarray, filt: str, edge: str) -> tuple[np.ndarray, np.ndarray]:
    """dh/dcolumn, dh/drow in float64."""
    smooth, deriv, norm = FILTER_WEIGHTS[filt]
    r = len(deriv) // 2
    rs = len(smooth) // 2
    hp = pad_exact(h, r, edge)
    H, W = h.shape
    dx = np.zeros((H, W))
    dy = np.zeros((H, W))
    for j, s in zip(range(-rs, rs + 1), smooth, strict=True):
        for i, d in zip(range(-r, r + 1), deriv, strict=True):
            if d == 0:
                continue
            dx += s * d * hp[r + j:r + j + H, r + i:r + i + W]
            dy += s * d * hp[r + i:r + i + H, r + j:r + j + W]
    return dx / norm, dy / norm


def normals(h, *, strength=8.0, filt="sobel3", edge="wrap", convention="opengl",
            invert_x=False, invert_y=False) -> np.ndarray:
    dx, dy = slopes(h, filt, edge)
    nx = -strength * dx
    ny = (strength if convention == "opengl" else -strength) * dy
    n = np.stack([nx, ny, np.ones_like(nx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    if invert_x:
        n[..., 0] *= -1
    if invert_y:
        n[..., 1] *= -1
    return n


def pack(n: np.ndarray, bits: int) -> np.ndarray:
    if bits == 32:
        return (n + 1) / 2
    top = 2**bits - 1
    return np.floor((n + 1) / 2 * top + 0.5).astype(np.uint8 if bits == 8 else np.uint16)


def assert_packs_normals(packed, normals, want, bits: int) -> None:
    """``packed`` (a kernel's packed map) against ``want`` = pack_normals(normals) on the host.

    The kernels pack the unrounded normal (fewer roundings), so a component whose level lies
    within float32 rounding of a tie may land one level off; everywhere else they are equal.
    """
    if bits == 32:
        np.testing.assert_allclose(packed, want, rtol=0, atol=1.2e-7)
        return
    top = 2**bits - 1
    level = (normals.astype(np.float64) + 1) / 2 * top
    near_tie = np.abs(level - np.floor(level) - 0.5) < top * 2.0**-21
    diff = packed.astype(np.int64) - want.astype(np.int64)
    assert np.abs(diff).max(initial=0) <= 1
    assert not diff[~near_tie].any(), f"{np.count_nonzero(diff[~near_tie])} values differ"


def srgb_to_linear(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def height(image: np.ndarray, source="luminance", srgb=False, invert=False) -> np.ndarray:
    img = np.asarray(image)
    scale = {np.uint8: 255.0, np.uint16: 65535.0}.get(img.dtype.type, 1.0)
    x = img.astype(np.float64) / scale
    if x.ndim == 2:
        x = x[..., None]
    c = x.shape[2]
    alpha = x[..., 1] if c == 2 else (x[..., 3] if c >= 4 else None)
    colour = x[..., :1] if c < 3 else x[..., :3]
    if srgb:
        colour = srgb_to_linear(colour)
    if source == "alpha":
        h = alpha
    elif colour.shape[2] == 1:
        h = colour[..., 0]
    elif source == "luminance":
        h = colour @ np.array([0.2126, 0.7152, 0.0722])
    elif source == "average":
        h = colour.mean(axis=2)
    elif source == "max":
        h = colour.max(axis=2)
    elif source == "min":
        h = colour.min(axis=2)
    else:
        h = colour[..., {"red": 0, "green": 1, "blue": 2}[source]]
    return 1 - h if invert else h


# -- detail stage (heightnorm.maps.detail) ---------------------------------------------------------

SCIPY_MODES = {"wrap": "wrap", "clamp": "nearest", "mirror": "mirror"}  # scipy.ndimage names


def gaussian(h, sigma, edge):
    """scipy.ndimage.gaussian_filter in float64 with the matching mode (truncate 4, its default)."""
    from scipy import ndimage
    return ndimage.gaussian_filter(np.asarray(h, np.float64), sigma, mode=SCIPY_MODES[edge])


def detail_bands(h, weights, edge):
    """G8 + w0 (h - G1) + w1 (G1 - G2) + w2 (G2 - G4) + w3 (G4 - G8), as written."""
    h = np.asarray(h, np.float64)
    g1, g2, g4, g8 = (gaussian(h, s, edge) for s in (1, 2, 4, 8))
    w0, w1, w2, w3 = weights
    return g8 + w0 * (h - g1) + w1 * (g1 - g2) + w2 * (g2 - g4) + w3 * (g4 - g8)


def srgb_encode(v):
    v = np.asarray(v, np.float64)
    return np.where(v <= 0.0031308, v * 12.92, 1.055 * np.abs(v) ** (1 / 2.4) - 0.055)


def dequantize_bounds(h, level, srgb=False, invert=False):
    h = np.asarray(h, np.float64)
    v = 1 - h if invert else h
    if srgb:
        e = srgb_encode(v)
        a, b = srgb_to_linear(e - level / 2), srgb_to_linear(e + level / 2)
    else:
        a, b = v - level / 2, v + level / 2
    return (1 - b, 1 - a) if invert else (a, b)


def dequantize(h, level, edge, schedule=((4, 8), (2, 8), (1, 16)), srgb=False, invert=False):
    """Box-constrained smoothing: v = 2 B3(h) - B5(h) over edge-consistent taps, clamped."""
    h0 = np.asarray(h, np.float64)
    lo, hi = dequantize_bounds(h0, level, srgb, invert)
    step = hi - lo
    H, W = h0.shape
    b5 = np.array([1.0, 4.0, 6.0, 4.0, 1.0])
    b3 = np.array([0.0, 1.0, 2.0, 1.0, 0.0])
    cur = h0
    for dil, count in schedule:
        rows = [edge_indices(np.arange(H) + a * dil, H, edge) for a in range(-2, 3)]
        cols = [edge_indices(np.arange(W) + b * dil, W, edge) for b in range(-2, 3)]
        taps = []
        for a in range(5):
            for b in range(5):
                d = dil * max(abs(a - 2), abs(b - 2))
                nb0 = h0[np.ix_(rows[a], cols[b])]
                ok = np.abs(nb0 - h0) <= (1.5 + 2.0 * d) * step
                taps.append((a, b, ok))
        for _ in range(count):
            s3 = n3 = s5 = n5 = 0.0
            for a, b, ok in taps:
                v = cur[np.ix_(rows[a], cols[b])]
                w5 = b5[a] * b5[b] * ok
                w3 = b3[a] * b3[b] * ok
                s5, n5 = s5 + w5 * v, n5 + w5
                s3, n3 = s3 + w3 * v, n3 + w3
            cur = np.clip(2 * s3 / n3 - s5 / n5, lo, hi)
    return cur
