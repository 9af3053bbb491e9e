"""Normal map -> height: the least-squares inverse of :func:`heightnorm.height_to_normal`.

The model is exactly the forward one (``kernels/maps/normals.cl``): each filter is separable,
a smoothing ``s`` across and an antisymmetric derivative ``d`` along, times a normaliser, and
reads beyond the border follow the edge mode (``edge_index`` in ``kernels/common.h``). The
slopes are recovered from the normals as ``dx = n_x / (n_z kx)``, ``dy = n_y / (n_z ky)`` with
the forward gains ``kx``, ``ky`` (strength, convention, inversions), and the height minimises

    |Dx h - dx|^2 + |Dy h - dy|^2 + lambda (|Lxx h|^2 + |Lyy h|^2)

with ``Dx``, ``Dy`` the forward filters and ``Lxx``, ``Lyy`` second differences (a curvature
penalty, ~omega^4, so it acts only near the filters' zeros at Nyquist and leaves the large
shapes alone). The solve is diagonal:

- ``wrap``: in the DFT, with the filter's own transfer function ``Dx = i D(wx) S(wy)``;
- ``mirror`` (whole-sample symmetric extension): DCT-I of h, DST-I of the slopes along them;
- ``clamp`` with radius-1 filters (identical to half-sample symmetric): DCT-II / DST-II;
- ``clamp`` with 5x5 filters, and any weighted problem: preconditioned conjugate gradients on
  the normal equations with the exact operators (the diagonal solve as preconditioner).

Frequencies where the model has no response (DC; every filter's Nyquist row and column) are
set to zero: the result has zero mean and no content there.

The diagonal solves take one of two routes to the same result: from the slopes (the transforms
of p and q, then the inverse: three transforms), or from the normal equations' right-hand side
``Dx^T p + Dy^T q`` computed on the device on the transform's extension (one transform and the
inverse: ~1.5x faster at 4096^2). The second amplifies its float32 rounding by 1 / |A|^2 rather
than 1 / |A|, which is harmless wherever regularization bounds the gain near the filters' zeros
(the default for 8- and 16-bit maps) and is not taken elsewhere (the exact inverse of float
maps; see ``_divergence_is_stable``).
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np

from ..cl.constants import EDGES
from ..validate import check_choice
from .convert import FLOAT_ENCODINGS, check_normal_array
from .normals import CONVENTIONS, DEFAULT_STRENGTH, FILTERS

__all__ = ["FILTER_TAPS", "QUANTISED_REGULARIZATION", "normal_to_height", "slopes_from_normals"]

#: Filter -> (smoothing taps, full and symmetric; derivative taps d1..dr of
#: ``sum_j d_j (h[n + j] - h[n - j])``; normaliser), as in kernels/maps/normals.cl.
FILTER_TAPS = {
    "central": ((1.0,), (1.0,), 0.5),
    "sobel3": ((1.0, 2.0, 1.0), (1.0,), 1 / 8),
    "scharr3": ((3.0, 10.0, 3.0), (1.0,), 1 / 32),
    "prewitt3": ((1.0, 1.0, 1.0), (1.0,), 1 / 6),
    "sobel5": ((1.0, 4.0, 6.0, 4.0, 1.0), (2.0, 1.0), 1 / 128),
    "prewitt5": ((1.0, 1.0, 1.0, 1.0, 1.0), (1.0, 2.0), 1 / 50),
}
#: Default curvature weight lambda for quantised maps: 8-bit maps' rounding noise (+-0.5 level)
#: divided by a response that vanishes at Nyquist would explode; the weight damps only the top
#: of the spectrum. Chosen from a sweep over strengths 2-32 and all edges (RMS error of a
#: smooth 256^2 surface; benchmarks/RESULTS.md, "Toolkit"): 8-bit is best at 1e-2..3e-2,
#: 16-bit at 1e-4..1e-3.
QUANTISED_REGULARIZATION = {np.dtype(np.uint8): 1e-2, np.dtype(np.uint16): 3e-4}
#: Model responses below this fraction of the largest are treated as zeros (no content).
_ZERO_RESPONSE = 1e-9
#: Largest gain 1 / (|A|^2 + lam R) over the upper half of the spectrum for which a diagonal
#: solve starts from the divergence (one transform and its inverse) instead of the slopes
#: (three), and conjugate gradients start from the DCT-II solution: see
#: :func:`_divergence_is_stable`.
_DIVERGENCE_MAX_GAIN = 1e3
#: Smallest n_z taken as is; flatter normals (a 90-degree slope) are clamped to this.
_MIN_NZ = 1e-3
_CG_ITERATIONS = 300
_CG_TOLERANCE = 1e-7
#: ... and for regularised maps (quantised ones by default) started from the DCT-II solution.
_CG_TOLERANCE_REGULARISED = 1e-5
#: The preconditioner's response floor, as a fraction of its peak.
_PRECONDITIONER_FLOOR = 1e-2


def _workers() -> int:
    return max(1, os.cpu_count() or 1)


# --- the 1-D pieces ------------------------------------------------------------------------

def _smooth_response(filt: str, w: np.ndarray) -> np.ndarray:
    s = FILTER_TAPS[filt][0]
    r = len(s) // 2
    out = np.full(w.shape, s[r], np.float64)
    for j in range(1, r + 1):
        out += 2.0 * s[r + j] * np.cos(j * w)
    return out


def _derivative_response(filt: str, w: np.ndarray) -> np.ndarray:
    """Real D(w) with the derivative's transfer function ``i D(w)`` (normaliser folded in)."""
    _, d, norm = FILTER_TAPS[filt]
    out = np.zeros(w.shape, np.float64)
    for j, dj in enumerate(d, start=1):
        out += 2.0 * dj * np.sin(j * w)
    return out * norm


def _curvature_response(w: np.ndarray) -> np.ndarray:
    """|second difference|^2 = 16 sin^4(w / 2)."""
    return 16.0 * np.sin(w / 2.0) ** 4


def _grid_frequencies(grid: str, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """(wy, wx), the frequencies of the rows and columns of ``grid``'s coefficients."""
    if grid == "dft":
        return 2 * np.pi * np.fft.fftfreq(h), 2 * np.pi * np.fft.rfftfreq(w)
    if grid == "dct1":
        return np.pi * np.arange(h) / max(h - 1, 1), np.pi * np.arange(w) / max(w - 1, 1)
    return np.pi * np.arange(h) / h, np.pi * np.arange(w) / w


def _model(grid: str, shape: tuple[int, int], filt: str, lam: float):
    """(ax, ay, inv) on ``grid``: the model's real responses ``Ax = Dr(wx) S(wy)``,
    ``Ay = S(wx) Dr(wy)`` (the derivative's transfer function is ``i Dr``) and float64
    ``1 / (Ax^2 + Ay^2 + lam R)``, 0 where the model has no response (below
    ``_ZERO_RESPONSE`` of its peak)."""
    wy, wx = _grid_frequencies(grid, *shape)
    sx, sy = _smooth_response(filt, wx)[None, :], _smooth_response(filt, wy)[:, None]
    dx, dy = _derivative_response(filt, wx)[None, :], _derivative_response(filt, wy)[:, None]
    ax, ay = dx * sy, sx * dy
    response = ax ** 2 + ay ** 2
    den = response.copy()
    if lam:
        den += lam * (_curvature_response(wx)[None, :] + _curvature_response(wy)[:, None])
    zero = response <= _ZERO_RESPONSE * response.max()
    return ax, ay, np.where(zero, 0.0, 1.0 / np.where(zero, 1.0, den))


@functools.lru_cache(maxsize=4)
def _solve_coefficients(grid: str, shape: tuple[int, int], filt: str, lam: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(cx, cy) with H = cx X + cy Y for the slopes' transforms X, Y on ``grid``.

    ``c = -i A inv`` on the DFT grid (complex64; conj(i A) = -i A) and ``c = -A inv`` on the
    DCT grids (float32; the odd extensions' transforms are -i times the DST, and
    (-i)(-i) = -1), with ``A`` and ``inv`` from :func:`_model`. Cached: one size is often
    solved again.
    """
    ax, ay, inv = _model(grid, shape, filt, lam)
    if grid == "dft":
        cx, cy = (-1j * ax * inv).astype(np.complex64), (-1j * ay * inv).astype(np.complex64)
    else:
        cx, cy = (-ax * inv).astype(np.float32), (-ay * inv).astype(np.float32)
    cx.setflags(write=False)
    cy.setflags(write=False)
    return cx, cy


def _spectral_solve(num_x: np.ndarray, num_y: np.ndarray, grid: str, shape: tuple[int, int],
                    filt: str, lam: float) -> np.ndarray:
    """cx X + cy Y (see :func:`_solve_coefficients`), computed in place in ``num_x``."""
    cx, cy = _solve_coefficients(grid, tuple(shape), filt, float(lam))
    num_x *= cx
    num_y *= cy
    num_x += num_y
    return num_x


# --- fast solvers, one per edge ------------------------------------------------------------

def _solve_wrap(p: np.ndarray, q: np.ndarray, filt: str, lam: float) -> np.ndarray:
    import scipy.fft as sfft
    h, w = p.shape
    workers = _workers()
    pf = sfft.rfft2(p, workers=workers)
    qf = sfft.rfft2(q, workers=workers)
    hf = _spectral_solve(pf, qf, "dft", (h, w), filt, lam)
    return _irfft2_in_place(sfft, hf, w, workers)


#: The transform grid of each edge mode's diagonal solve (clamp: radius-1 filters only).
_EDGE_GRIDS = {"wrap": "dft", "mirror": "dct1", "clamp": "dct2"}


@functools.lru_cache(maxsize=4)
def _inverse_response(grid: str, shape: tuple[int, int], filt: str, lam: float) -> np.ndarray:
    """float32 ``inv`` of :func:`_model` on ``grid``: the height's coefficients are this times
    the transform of ``Dx^T p + Dy^T q``, which equals :func:`_solve_coefficients`'s
    ``cx X + cy Y`` (on the DFT grid the transform of ``Dx^T p`` is ``conj(i Ax) X = -i Ax X``;
    on the DCT grids the odd extensions' -i cancels in the same way)."""
    inv = _model(grid, shape, filt, lam)[2].astype(np.float32)
    inv.setflags(write=False)
    return inv


@functools.lru_cache(maxsize=8)
def _divergence_is_stable(grid: str, shape: tuple[int, int], filt: str, lam: float) -> bool:
    """Whether the diagonal solve may start from the divergence (:func:`_solve_divergence`).

    Its float32 rounding is white, and the solve multiplies it by 1 / |A|^2 where the slopes'
    route multiplies the slopes' rounding by 1 / |A|. That matters only near the filters' zeros
    at Nyquist, where the height has no content: without regularization (the exact inverse of
    float maps) the gain there reaches 1e9 (sobel3) and the noise would swamp the result. With
    the quantised inputs' default regularization it stays at 100-550 (8- and 16-bit). So: the
    divergence where the gain over the upper half of the spectrum is at most
    :data:`_DIVERGENCE_MAX_GAIN`; never without regularization (no full-size response is built
    for those: the answer would be no for nearly every filter and size).
    """
    if not lam:
        return False
    inv = _inverse_response(grid, shape, filt, lam)
    wy, wx = _grid_frequencies(grid, *shape)
    high = (np.abs(wy)[:, None] > np.pi / 2) | (np.abs(wx)[None, :] > np.pi / 2)
    return not high.any() or float(inv[high].max()) <= _DIVERGENCE_MAX_GAIN


def _solve_divergence(div: np.ndarray, filt: str, edge: str, lam: float) -> np.ndarray:
    """The diagonal solve from the right-hand side ``Dx^T p + Dy^T q`` (overwritten): one
    transform and its inverse (two real FFTs for wrap, two 2-D DCTs otherwise)."""
    import scipy.fft as sfft
    workers = _workers()
    grid = _EDGE_GRIDS[edge]
    inv = _inverse_response(grid, div.shape, filt, float(lam))
    if grid == "dft":
        hf = sfft.rfft2(div, workers=workers)
        hf *= inv
        return _irfft2_in_place(sfft, hf, div.shape[1], workers)
    kind = 1 if grid == "dct1" else 2
    ht = sfft.dctn(div, type=kind, workers=workers, overwrite_x=True)
    ht *= inv
    return sfft.idctn(ht, type=kind, workers=workers,
                      overwrite_x=True).astype(np.float32, copy=False)


def _irfft2_in_place(sfft, hf: np.ndarray, width: int, workers: int) -> np.ndarray:
    """scipy's ``irfft2(hf, s=(h, width))`` in two steps that overwrite ``hf``: the same values,
    ~25% faster at 4096^2 (benchmarks/RESULTS.md, "Toolkit")."""
    hf = sfft.ifft(hf, axis=0, workers=workers, overwrite_x=True)
    return sfft.irfft(hf, n=width, axis=1, workers=workers,
                      overwrite_x=True).astype(np.float32, copy=False)


def _odd_transform(sfft, v: np.ndarray, axis: int, kind: int, workers: int) -> np.ndarray:
    """The odd extension's DFT / (-i) on the even extension's frequency grid along ``axis``."""
    n = v.shape[axis]
    out = np.zeros(v.shape, np.float32)
    if kind == 1:  # whole-sample: frequencies pi k / (n - 1), k = 0..n-1; ends are 0
        if n > 2:
            inner = np.take(v, np.arange(1, n - 1), axis=axis)
            t = sfft.dst(inner, type=1, axis=axis, workers=workers)
            index = [slice(None)] * v.ndim
            index[axis] = slice(1, n - 1)
            out[tuple(index)] = t
    else:  # half-sample: frequencies pi k / n, k = 0..n-1; DST-II index k - 1 is frequency k
        t = sfft.dst(v, type=2, axis=axis, workers=workers)
        index = [slice(None)] * v.ndim
        index[axis] = slice(1, n)
        src = [slice(None)] * v.ndim
        src[axis] = slice(0, n - 1)
        out[tuple(index)] = t[tuple(src)]
    return out


def _solve_symmetric(p: np.ndarray, q: np.ndarray, filt: str, lam: float, kind: int
                     ) -> np.ndarray:
    """mirror (kind 1: DCT-I) or half-sample symmetric (kind 2: DCT-II, clamp at radius 1)."""
    import scipy.fft as sfft
    h, w = p.shape
    workers = _workers()
    px = _odd_transform(sfft, p, 1, kind, workers)
    pt = sfft.dct(px, type=kind, axis=0, workers=workers)
    qy = _odd_transform(sfft, q, 0, kind, workers)
    qt = sfft.dct(qy, type=kind, axis=1, workers=workers)
    ht = _spectral_solve(pt, qt, "dct1" if kind == 1 else "dct2", (h, w), filt, lam)
    out = sfft.idctn(ht, type=kind, workers=workers)
    return out.astype(np.float32, copy=False)


def _solve_fast(p, q, filt, edge, lam):
    if edge == "wrap":
        return _solve_wrap(p, q, filt, lam)
    if edge == "mirror":
        return _solve_symmetric(p, q, filt, lam, 1)
    return _solve_symmetric(p, q, filt, lam, 2)  # exact for radius 1, a preconditioner else


# --- exact operators (float64) for conjugate gradients --------------------------------------

def _filter_taps(filt: str) -> tuple[np.ndarray, np.ndarray]:
    s, d, norm = FILTER_TAPS[filt]
    r = max(len(s) // 2, len(d))
    smooth = np.zeros(2 * r + 1)
    smooth[r - len(s) // 2:r + len(s) // 2 + 1] = s
    deriv = np.zeros(2 * r + 1)
    for j, dj in enumerate(d, start=1):
        deriv[r + j], deriv[r - j] = dj * norm, -dj * norm
    return smooth, deriv


def _edge_indices(n: int, offset: int, edge: str) -> np.ndarray:
    """``edge_index(i + offset, n, edge)`` of kernels/common.h for i = 0..n-1."""
    i = np.arange(n) + offset
    if edge == "wrap":
        return i % n
    if edge == "clamp":
        return np.clip(i, 0, n - 1)
    period = 2 * (n - 1)
    if period == 0:
        return np.zeros(n, np.int64)
    r = i % period
    return np.where(r >= n, period - r, r)


def _matrix_1d(n: int, taps: np.ndarray, edge: str):
    """The (n, n) sparse matrix of ``out[i] = sum_j taps[j] v[edge(i + j - r)]``."""
    import scipy.sparse as sp
    r = len(taps) // 2
    rows, cols, vals = [], [], []
    for j, t in enumerate(taps):
        if t:
            rows.append(np.arange(n))
            cols.append(_edge_indices(n, j - r, edge))
            vals.append(np.full(n, t))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def forward_slopes(height: np.ndarray, *, filter: str = "sobel3", edge: str = "wrap"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """float64 (dx, dy) of the forward filter on ``height``: the model this module inverts.

    Examples
    --------
    >>> import numpy as np
    >>> ramp = np.tile(np.arange(6.0), (6, 1))
    >>> float(forward_slopes(ramp, edge="clamp")[0][2, 2])
    1.0
    """
    smooth, deriv = _filter_taps(filter)
    h = np.asarray(height, np.float64)
    rows, cols = h.shape
    sy, sx = _matrix_1d(rows, smooth, edge), _matrix_1d(cols, smooth, edge)
    dy, dx = _matrix_1d(rows, deriv, edge), _matrix_1d(cols, deriv, edge)
    return sy @ (dx @ h.T).T, dy @ (sx @ h.T).T


def _bands(matrix) -> list[tuple[int, np.ndarray]]:
    """The non-zero diagonals ``(k, m[j, j + k])`` of a sparse (n, n) matrix (a few for the
    1-D operators: their taps, and for wrap the corners' far diagonals)."""
    coo = matrix.tocoo()
    out = []
    for k in np.unique(coo.col - coo.row):
        d = np.asarray(matrix.diagonal(int(k)), np.float64)
        if np.any(d):
            out.append((int(k), d))
    return out


def _right_product(m: np.ndarray, bands) -> np.ndarray:
    """``m @ a.T`` for the banded (w, w) matrix ``a`` given by :func:`_bands`: column j of the
    result is ``sum_k a[j, j + k] m[:, j + k]``."""
    w = m.shape[1]
    out = np.zeros_like(m)
    for k, d in bands:
        if k >= 0:
            out[:, :w - k] += m[:, k:] * d
        else:
            out[:, -k:] += m[:, :w + k] * d
    return out


def _solve_cg(p, q, filt, edge, lam, weights) -> np.ndarray:
    """Conjugate gradients on the normal equations with the exact sparse operators, the
    diagonal solve of the nearest symmetric-extension problem as preconditioner."""
    import scipy.sparse.linalg as spl
    h, w = p.shape
    smooth, deriv = _filter_taps(filt)
    # The 2-D operators are Kronecker products of 1-D ones, applied as such (no 2-D matrix
    # is built): Dx H = Sy H Dcol^T, Dy H = Drow H Scol^T, and their transposes.
    s_row, s_col = _matrix_1d(h, smooth, edge), _matrix_1d(w, smooth, edge)
    d_row, d_col = _matrix_1d(h, deriv, edge), _matrix_1d(w, deriv, edge)
    s_row_t, d_row_t = s_row.T.tocsr(), d_row.T.tocsr()
    # right-hand factors as bands (no transposed copies of the image)
    d_col_b, s_col_b = _bands(d_col), _bands(s_col)
    d_col_tb, s_col_tb = _bands(d_col.T), _bands(s_col.T)

    def forward(x):
        return _right_product(s_row @ x, d_col_b), _right_product(d_row @ x, s_col_b)

    def adjoint(a, b):
        out = _right_product(s_row_t @ a, d_col_tb)
        out += _right_product(d_row_t @ b, s_col_tb)
        return out

    curvature = None
    if lam:
        second = np.array([1.0, -2.0, 1.0])
        l_row, l_col = _matrix_1d(h, second, edge), _matrix_1d(w, second, edge)
        curvature = ((l_row.T @ l_row).tocsr(), _bands((l_col.T @ l_col).tocsr()))

    def normal(x):
        x = x.reshape(h, w)
        a, b = forward(x)
        if weights is not None:
            a, b = a * weights, b * weights
        out = adjoint(a, b)
        if curvature is not None:
            out += lam * (_right_product(x, curvature[1]) + curvature[0] @ x)
        out = out.ravel()
        return out - out.mean()

    if weights is not None:
        p, q = p * weights, q * weights
    rhs = adjoint(p, q).ravel()
    rhs -= rhs.mean()
    scale = 1.0 if weights is None else max(float(weights.mean()), 1e-6)
    symbol = _normal_symbol(filt, edge, h, w, lam) / scale
    kind = 0 if edge == "wrap" else (1 if edge == "mirror" else 2)

    def precondition(r):
        out = _apply_symbol(r.reshape(h, w), symbol, kind).ravel()
        return out - out.mean()

    n = h * w
    a_op = spl.LinearOperator((n, n), matvec=normal, dtype=np.float64)
    m_op = spl.LinearOperator((n, n), matvec=precondition, dtype=np.float64)
    x0 = None
    if weights is None and edge == "clamp" and _divergence_is_stable("dct2", (h, w), filt, lam):
        # the half-sample symmetric problem's exact solution differs from clamp's only near
        # the border (where 5x5 filters read index -2 as 0 instead of 1): start there. Not
        # where its gain near Nyquist is unbounded (no or little regularization): that would
        # blow up the mismatch
        x0 = _solve_symmetric(p.astype(np.float32), q.astype(np.float32), filt, lam,
                              2).astype(np.float64).ravel()
        x0 -= x0.mean()
    # regularised maps (quantised ones by default) carry ~1e-2 of error anyway: from x0, 1e-5
    # gives ~5 iterations and a height within 1e-5 of the range of the 1e-7 one (RESULTS.md)
    rtol = _CG_TOLERANCE_REGULARISED if x0 is not None else _CG_TOLERANCE
    x, _ = spl.cg(a_op, rhs, x0=x0, M=m_op, rtol=rtol, maxiter=_CG_ITERATIONS)
    x = x.reshape(h, w)
    return (x - x.mean()).astype(np.float32)


def _apply_symbol(r: np.ndarray, symbol: np.ndarray, kind: int) -> np.ndarray:
    import scipy.fft as sfft
    if kind == 0:
        return sfft.irfft2(sfft.rfft2(r) * symbol, s=r.shape)
    return sfft.idctn(sfft.dctn(r, type=kind) * symbol, type=kind)


def _normal_symbol(filt: str, edge: str, h: int, w: int, lam: float) -> np.ndarray:
    """1 / (|Dx|^2 + |Dy|^2 + lam R) of the diagonal model, floored so it stays bounded."""
    wy, wx = _grid_frequencies(_EDGE_GRIDS[edge], h, w)
    sx, sy = _smooth_response(filt, wx)[None, :], _smooth_response(filt, wy)[:, None]
    dx, dy = _derivative_response(filt, wx)[None, :], _derivative_response(filt, wy)[:, None]
    den = (dx * sy) ** 2 + (sx * dy) ** 2
    den = den + lam * (_curvature_response(wx)[None, :] + _curvature_response(wy)[:, None])
    den = np.maximum(den, _PRECONDITIONER_FLOOR * den.max())
    out = 1.0 / den
    out[0, 0] = 0.0
    return out


# --- the public function -------------------------------------------------------------------

def _gains(strength, convention, invert_x, invert_y) -> tuple[float, float]:
    if isinstance(strength, bool) or not isinstance(strength, (int, float, np.number)):
        raise TypeError(f"strength must be a real number, not {type(strength).__name__}")
    strength = float(strength)
    if not math.isfinite(strength) or strength == 0 or abs(strength) > 1e6:
        raise ValueError(f"strength must be a finite non-zero number with |strength| <= 1e6, "
                         f"not {strength!r}")
    check_choice("convention", convention, CONVENTIONS)
    kx = -strength * (-1.0 if invert_x else 1.0)
    ky = strength * (1.0 if convention == "opengl" else -1.0) * (-1.0 if invert_y else 1.0)
    return kx, ky


#: Argument types of slopes.cl's slopes_divergence kernels (None: a buffer).
_DIVERGENCE_ARGS = (None, None, None, np.int32, np.int32) + (np.float32,) * 6

_SOURCE_TYPES = {np.dtype(np.uint8): "uchar", np.dtype(np.uint16): "ushort",
                 np.dtype(np.float32): "float"}


def _decode_arguments(normals, strength, convention, invert_x, invert_y, float_encoding):
    """The normals as a contiguous array, and (scale, offset, 1 / kx, 1 / ky) for slopes.cl."""
    kx, ky = _gains(strength, convention, invert_x, invert_y)
    normals = check_normal_array(normals)
    check_choice("float_encoding", float_encoding, FLOAT_ENCODINGS)
    if normals.dtype.kind == "f" and normals.dtype != np.float32:
        normals = normals.astype(np.float32)
    normals = np.ascontiguousarray(normals)
    if normals.shape[0] * normals.shape[1] >= 2**31:
        raise ValueError("normals has more than 2**31 - 1 pixels")
    if normals.dtype.kind == "u":
        scale, offset = 2.0 / np.iinfo(normals.dtype).max, -1.0
    elif float_encoding == "packed":
        scale, offset = 2.0, -1.0
    else:
        scale, offset = 1.0, 0.0
    return normals, (scale, offset, 1.0 / kx, 1.0 / ky)


def _enqueue_slopes(rt, normals: np.ndarray, decode: tuple, p_buf, q_buf):
    """Launch slopes.cl's normal_slopes on ``normals`` into the buffers. Returns its event and
    the buffer of ``normals``, which the caller holds until the event has completed (kernel
    arguments do not keep a buffer alive)."""
    import pyopencl as cl
    height, width, channels = normals.shape
    count = height * width
    kernel = rt.kernel("maps/slopes", "normal_slopes",
                       (f"HN_SOURCE_T={_SOURCE_TYPES[normals.dtype]}",))
    scale, offset, gx, gy = decode
    src = rt.input_buffer(normals)
    kernel.set_args(src, p_buf, q_buf, np.int32(count), np.int32(channels), np.float32(scale),
                    np.float32(offset), np.float32(gx), np.float32(gy), np.float32(_MIN_NZ))
    return cl.enqueue_nd_range_kernel(rt.queue, kernel, (count,), None), src


def slopes_from_normals(normals, *, strength: float = DEFAULT_STRENGTH,
                        convention: str = "opengl", invert_x: bool = False,
                        invert_y: bool = False, float_encoding: str = "unit", device=None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Height slopes (dh/dcolumn, dh/drow) per pixel that ``height_to_normal`` would have made
    these normals from: ``n_x / (n_z kx)``, ``n_y / (n_z ky)`` (n_z clamped to 1e-3), on the
    device (kernels/maps/slopes.cl).

    Examples
    --------
    >>> import numpy as np
    >>> n = np.array([[[-0.6, 0.0, 0.8]]], np.float32)
    >>> [float(v[0, 0]) for v in slopes_from_normals(n, strength=1)]
    [0.75, 0.0]
    """
    normals, decode = _decode_arguments(normals, strength, convention, invert_x, invert_y,
                                        float_encoding)
    return _slopes(normals, decode, device)


def _slopes(normals: np.ndarray, decode: tuple, device) -> tuple[np.ndarray, np.ndarray]:
    """slopes_from_normals() of normals already checked by :func:`_decode_arguments`."""
    from ..cl.runtime import get_runtime, host_empty
    height, width = normals.shape[:2]
    rt = get_runtime(device)
    p, q = host_empty((height, width), np.float32), host_empty((height, width), np.float32)
    dst_p, dst_q = rt.output_buffer(p), rt.output_buffer(q)
    event, _src = _enqueue_slopes(rt, normals, decode, dst_p, dst_q)
    rt.read_into(p, dst_p, wait_for=[event])
    rt.read_into(q, dst_q, wait_for=[event])
    return p, q


def _divergence(normals: np.ndarray, decode: tuple, filt: str, edge: str, device
                ) -> np.ndarray:
    """``Dx^T p + Dy^T q`` on ``edge``'s extension (slopes.cl's slopes_divergence), straight
    from the normals: the slopes stay on the device."""
    from ..cl.launch import enqueue, split_rects, typed_kernel
    from ..cl.runtime import get_runtime, host_empty
    smooth, deriv, norm = FILTER_TAPS[filt]
    height, width = normals.shape[:2]
    rt = get_runtime(device)
    nbytes = 4 * height * width
    p_buf = rt.reusable_buffer("integrate-p", nbytes)
    q_buf = rt.reusable_buffer("integrate-q", nbytes)
    event, _src = _enqueue_slopes(rt, normals, decode, p_buf, q_buf)
    r = len(smooth) // 2
    taps = [smooth[r + j] if j <= r else 0.0 for j in range(3)]
    d = list(deriv) + [0.0] * (2 - len(deriv))
    defines = ("HN_SOURCE_T=float", f"HN_SMOOTH_R={r}", f"HN_DERIV_R={len(deriv)}",
               f"HN_DIV_EDGE={EDGES[edge]}")
    div = host_empty((height, width), np.float32)
    out = rt.output_buffer(div)
    args = (p_buf, q_buf, out, width, height, *taps, *d, norm)
    # mirror's odd extension is 0 on the first and last slopes: the interior never reads them
    reach = max(r, len(deriv)) + (edge == "mirror")
    interior, borders = split_rects(width, height, reach, reach)
    events = []
    if interior is not None:
        kernel = typed_kernel(rt, "maps/slopes", "slopes_divergence_interior", _DIVERGENCE_ARGS,
                              defines)
        x, y, w, h = interior
        events.append(enqueue(rt, kernel, args, (w, h), offset=(x, y), wait_for=[event]))
    kernel = typed_kernel(rt, "maps/slopes", "slopes_divergence_border", _DIVERGENCE_ARGS,
                          defines)
    for x, y, w, h in borders:
        events.append(enqueue(rt, kernel, args, (w, h), offset=(x, y), wait_for=[event]))
    rt.read_into(div, out, wait_for=events)
    return div


def normal_to_height(normals, *, strength: float = DEFAULT_STRENGTH, filter: str = "sobel3",
                     edge: str = "wrap", convention: str = "opengl", invert_x: bool = False,
                     invert_y: bool = False, float_encoding: str = "unit",
                     regularization: float | None = None, remove_slope_bias: bool = False,
                     weights=None, device=None) -> np.ndarray:
    """Integrate a normal map into a height map: the least-squares inverse of
    :func:`heightnorm.height_to_normal` with the same options.

    ``normal_to_height(height_to_normal(h, **o), **o)`` equals ``h - h.mean()`` to float32
    accuracy for heights without content on the filter's null frequencies (DC, and the Nyquist
    row and column where every filter's response is zero).

    Parameters
    ----------
    normals : ndarray
        (H, W, 3|4) uint8/uint16 packed map, (H, W, 2) two-channel packed map (z rebuilt), or
        float (H, W, 3): unit vectors, or packed [0, 1] values with ``float_encoding="packed"``.
    strength, filter, edge, convention, invert_x, invert_y
        The options the map was made with (see :func:`heightnorm.height_to_normal`). For maps
        from other tools try ``filter="central"`` and the tool's gain as ``strength``.
    float_encoding : {"unit", "packed"}
        How float arrays are read.
    regularization : float, optional
        Curvature weight lambda (see the module notes): damps the top of the spectrum, where
        the filters' response vanishes and quantisation noise would be amplified. Default:
        0 for float inputs (exact inverse), 0.01 for 8-bit and 3e-4 for 16-bit maps.
    remove_slope_bias : bool
        Subtract the mean slope first: a map whose flat is 127 instead of 128 otherwise
        integrates to a ramp with ``clamp`` or ``mirror`` (``wrap`` ignores a constant slope).
    weights : ndarray, optional
        (H, W) non-negative weight per pixel (0: unreliable, ignored); solved by conjugate
        gradients.
    device : pyopencl.Device or str, optional
        OpenCL device for decoding the map into slopes and, for the diagonal solves of
        regularised maps, their divergence (the transforms run on the host).

    Returns
    -------
    ndarray
        float32 (H, W) height with zero mean, in the units ``height_to_normal`` takes.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> y, x = np.mgrid[0:32, 0:32] * (2 * np.pi / 32)
    >>> h = (0.1 * np.sin(x) * np.cos(2 * y)).astype(np.float32)
    >>> back = heightnorm.normal_to_height(heightnorm.height_to_normal(h))
    >>> bool(np.abs(back - h).max() < 1e-5)
    True
    """
    check_choice("filter", filter, tuple(FILTERS))
    check_choice("edge", edge, tuple(EDGES))
    normals, decode = _decode_arguments(normals, strength, convention, invert_x, invert_y,
                                        float_encoding)
    shape = normals.shape[:2]
    if regularization is None:
        lam = QUANTISED_REGULARIZATION.get(normals.dtype, 0.0)
    else:
        if isinstance(regularization, bool) or not isinstance(regularization,
                                                             (int, float, np.number)) \
                or not math.isfinite(regularization) or regularization < 0:
            raise ValueError(f"regularization must be a finite number >= 0 or None, not "
                             f"{regularization!r}")
        lam = float(regularization)
    if weights is not None:
        if not isinstance(weights, np.ndarray) or weights.shape != shape:
            raise ValueError(f"weights must be an (H, W) array of shape {shape}, not "
                             f"{getattr(weights, 'shape', type(weights).__name__)}")
        weights = weights.astype(np.float64)
        if not np.isfinite(weights).all() or (weights < 0).any() or not weights.any():
            raise ValueError("weights must be finite, >= 0 and not all zero")
    radius = FILTERS[filter]
    symmetric = edge == "mirror" or (edge == "clamp" and radius == 1)
    if (weights is None and (edge == "wrap" or (symmetric and not remove_slope_bias))
            and min(shape) > max(2, radius)
            and _divergence_is_stable(_EDGE_GRIDS[edge], tuple(shape), filter, lam)):
        # A constant slope has no divergence under wrap, so remove_slope_bias changes nothing.
        div = _divergence(normals, decode, filter, edge, device)
        height = _solve_divergence(div, filter, edge, lam)
        height -= height.mean(dtype=np.float64)
        return height.astype(np.float32, copy=False)
    p, q = _slopes(normals, decode, device)
    if remove_slope_bias:
        if weights is None:
            p -= p.mean(dtype=np.float64)
            q -= q.mean(dtype=np.float64)
        else:
            p -= np.float32(np.average(p, weights=weights))
            q -= np.float32(np.average(q, weights=weights))
    if edge == "mirror" and min(shape) < 2:
        raise ValueError(f"normals of shape {shape} are too small for edge='mirror' (at least "
                         f"2 pixels each way)")
    exact_fast = edge != "clamp" or radius == 1
    if weights is None and exact_fast:
        height = _solve_fast(p, q, filter, edge, lam)
    else:
        if min(shape) <= 2 * radius:
            raise ValueError(f"normals of shape {shape} are too small for filter={filter!r} "
                             f"with edge={edge!r} or weights (at least {2 * radius + 1} pixels "
                             f"each way)")
        height = _solve_cg(p.astype(np.float64), q.astype(np.float64), filter, edge, lam,
                           weights)
    height -= height.mean(dtype=np.float64)
    return height.astype(np.float32, copy=False)



