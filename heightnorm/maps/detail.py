"""Detail controls on the height before the normals (kernels/maps/filters.cl), all on the device.

The chain, each step optional, runs in this order between height extraction and the normals:

1. **dequantize**: removes the staircase of 8-bit heights. Every pixel may move only within the
   heights its stored level stands for (plus or minus half a level), so no edge moves by more than
   half a level. Inside that box, :data:`DEQUANTIZE_SCHEDULE` iterations of
   ``v = 2 B3(h) - B5(h)`` (3x3 and 5x5 binomials with taps 4, 2, then 1 pixels apart), each
   clamped to the box; ``2 B3 - B5`` keeps planes and quadrics, so ramps and curved surfaces come
   out smooth. A tap joins only if its original height lies within ``1.5 + 2 d`` levels of the
   centre's (``d`` its distance in pixels): no smoothing across strong edges.
2. **flatten** (sigma ``f``): ``h - G_f(h)``, removing large-scale shading baked into photos.
3. **blur** (sigma ``b``): ``G_b(h)``, against photo noise.
4. **detail bands** (weights ``w0..w3``): with ``G_s`` the Gaussian of sigma ``s`` pixels,

   ``h' = G8 + w0 (h - G1) + w1 (G1 - G2) + w2 (G2 - G4) + w3 (G4 - G8)``

   i.e. the bands finest (below ~1 px) to largest (4-8 px) scaled by ``w0..w3`` on top of the
   base ``G8``; computed as the equal sum ``w0 h + (w1 - w0) G1 + (w2 - w1) G2 + (w3 - w2) G4 +
   (1 - w3) G8``. All ones is the identity and is skipped, so it reproduces the plain result
   bit for bit.

``G_s`` is the separable Gaussian ``scipy.ndimage.gaussian_filter(h, s, truncate=4)`` computes:
weights ``exp(-k^2 / (2 s^2))`` for ``|k| <= radius = int(4 s + 0.5)``, normalised to sum 1, with
the normals' edge rule (``wrap`` = scipy's ``"wrap"``, ``clamp`` = ``"nearest"``, ``mirror`` =
``"mirror"``) for any image size.

Tiled or streamed processing needs :attr:`DetailSettings.radius` more halo pixels on each side
than the normals filter's radius to give the same result as the whole image.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pyopencl as cl

from ..cl.constants import EDGES, FILTER_LANES
from ..cl.launch import enqueue, split_rects, typed_kernel
from ..cl.runtime import Runtime, get_runtime
from ..settings import (
    DEQUANTIZE_RADIUS,
    DEQUANTIZE_SCHEDULE,
    DETAIL_SIGMAS,
    MAX_SIGMA,
    DetailSettings,
    gaussian_radius,
)
from ..validate import check_choice, check_sigma

__all__ = ["DEQUANTIZE_RADIUS", "DEQUANTIZE_SCHEDULE", "DETAIL_SIGMAS", "MAX_SIGMA",
           "DetailSettings", "blur_height", "enqueue_blur", "enqueue_detail", "filter_height",
           "gaussian_radius", "gaussian_weights"]

#: Assumed quantisation step of float heights (8-bit sources are the usual staircases).
FLOAT_LEVEL = 1.0 / 255.0



@lru_cache(maxsize=64)
def gaussian_weights(sigma: float) -> np.ndarray:
    """The ``2 * radius + 1`` float32 weights of the Gaussian of ``sigma`` (sum 1, read-only).

    Computed in float64 as scipy.ndimage does, then rounded to float32.

    Examples
    --------
    >>> from heightnorm.maps.detail import gaussian_weights
    >>> gaussian_weights(1.0).shape, round(float(gaussian_weights(1.0).sum()), 6)
    ((9,), 1.0)
    """
    radius = gaussian_radius(sigma)
    k = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 / (float(sigma) ** 2) * k * k) if radius > 0 else np.ones(1)
    w = (w / w.sum()).astype(np.float32)
    w.setflags(write=False)
    return w


# -- launching --------------------------------------------------------------------------------

#: Work-group width of the ``*_interior`` launches (any device allows 32 x 1).
GROUP = 32
#: Scalar argument types (None: a buffer) of the filters.cl kernels, before the launch's own
#: trailing arguments: (x_begin, x_end) for ``*_interior``, the edge code for ``*_border``.
_BLUR_ARGS = (None, None, np.int32, np.int32, None, np.int32)  # src, dst, width, height, w, r
_DEQUANTIZE_ARGS = (None, None, None, None, None, np.int32, np.int32, np.int32)
_INTERIOR_TAIL = (np.int32, np.int32)
_BORDER_TAIL = (np.int32,)


def _enqueue_split(rt: Runtime, name: str, args, scalars, edge: str, shape, rx: int, ry: int,
                   wait_for) -> list[cl.Event]:
    """Launch ``name``_interior (FILTER_LANES pixels per work-item) and ``name``_border over
    ``shape`` (see :func:`heightnorm.cl.launch.split_rects`)."""
    height, width = shape
    interior, borders = split_rects(width, height, rx, ry, lanes=FILTER_LANES)
    events = []
    if interior is not None:
        kernel = typed_kernel(rt, "maps/filters", name + "_interior", scalars + _INTERIOR_TAIL)
        x, y, w, h = interior
        items = -(-(w // FILTER_LANES) // GROUP) * GROUP  # rounded up; the kernel skips the rest
        events.append(enqueue(rt, kernel, (*args, x, x + w), (items, h), (GROUP, 1),
                              offset=(0, y), wait_for=wait_for))
    kernel = typed_kernel(rt, "maps/filters", name + "_border", scalars + _BORDER_TAIL)
    for x, y, w, h in borders:
        events.append(enqueue(rt, kernel, (*args, EDGES[edge]), (w, h), offset=(x, y),
                              wait_for=wait_for))
    return events


def _enqueue_axpby(rt: Runtime, x, y, dst, a: float, b: float, npix: int, wait_for):
    kernel = typed_kernel(rt, "maps/filters", "axpby", (None, None, None, np.float32, np.float32))
    return [enqueue(rt, kernel, (x, y, dst, a, b), (npix,), wait_for=wait_for)]


def enqueue_blur(rt: Runtime, src: cl.Buffer, dst: cl.Buffer, shape: tuple[int, int],
                 sigma: float, edge: str, wait_for=None) -> tuple[cl.Buffer, list[cl.Event]]:
    """Gaussian of ``sigma`` from ``src`` into ``dst`` (H, W floats; must differ from ``src``).

    Returns ``(dst, events)``.
    """
    height, width = shape
    weights = gaussian_weights(float(sigma))
    radius = (weights.size - 1) // 2
    wbuf = rt.input_buffer(weights)
    tmp = rt.scratch_buffer(height * width * 4)
    common = (width, height, wbuf, radius)
    events = _enqueue_split(rt, "blur_rows", (src, tmp, *common), _BLUR_ARGS, edge, shape,
                            radius, 0, wait_for)
    return dst, _enqueue_split(rt, "blur_cols", (tmp, dst, *common), _BLUR_ARGS, edge, shape,
                               0, radius, events)


def _enqueue_dequantize(rt: Runtime, heights, shape, edge: str, *, level: float, srgb: bool,
                        invert: bool, wait_for):
    height, width = shape
    npix = height * width
    lo, hi = rt.scratch_buffer(npix * 4), rt.scratch_buffer(npix * 4)
    kernel = typed_kernel(rt, "maps/filters", "dequantize_bounds",
                          (None, None, None, np.float32, np.int32, np.int32))
    events = [enqueue(rt, kernel, (heights, lo, hi, level, int(srgb), int(invert)), (npix,),
                      wait_for=wait_for)]
    ping, pong = rt.scratch_buffer(npix * 4), rt.scratch_buffer(npix * 4)
    src = heights
    for dil, count in DEQUANTIZE_SCHEDULE:
        for _ in range(count):
            dst = ping if src is not ping else pong
            args = (heights, lo, hi, src, dst, width, height, dil)
            events = _enqueue_split(rt, "dequantize", args, _DEQUANTIZE_ARGS, edge, shape,
                                    2 * dil, 2 * dil, events)
            src = dst
    return src, events


def enqueue_detail(rt: Runtime, heights: cl.Buffer, shape: tuple[int, int],
                   settings: DetailSettings, *, edge: str, level: float = FLOAT_LEVEL,
                   srgb: bool = False, invert: bool = False, wait_for=None):
    """Run the detail chain on the float heights in ``heights`` (not modified).

    ``level`` is one quantisation step of the input in height units (1/255 for 8-bit) and
    ``srgb`` / ``invert`` say how the height was extracted (for dequantize only).

    Returns
    -------
    (buffer, events)
        The buffer holding the result (``heights`` itself when nothing is active) and the events
        to wait for (``wait_for`` when nothing is active).
    """
    if not settings.active:
        return heights, wait_for
    height, width = shape
    npix = height * width
    cur, events = heights, wait_for
    if settings.dequantize:
        cur, events = _enqueue_dequantize(rt, cur, shape, edge, level=level, srgb=srgb,
                                          invert=invert, wait_for=events)
    if settings.flatten is not None:
        low, out = rt.scratch_buffer(npix * 4), rt.scratch_buffer(npix * 4)
        _, events = enqueue_blur(rt, cur, low, shape, settings.flatten, edge, events)
        events = _enqueue_axpby(rt, cur, low, out, 1.0, -1.0, npix, events)
        cur = out
    if gaussian_radius(settings.blur) > 0:
        out = rt.scratch_buffer(npix * 4)
        _, events = enqueue_blur(rt, cur, out, shape, settings.blur, edge, events)
        cur = out
    if settings.detail is not None:
        c0, terms = settings.band_terms
        out, low = rt.scratch_buffer(npix * 4), rt.scratch_buffer(npix * 4)
        first = True
        for sigma, c in terms:
            _, events = enqueue_blur(rt, cur, low, shape, sigma, edge, events)
            if first:
                events = _enqueue_axpby(rt, cur, low, out, c0, c, npix, events)
                first = False
            else:
                events = _enqueue_axpby(rt, out, low, out, 1.0, c, npix, events)
        if first:  # no blurred terms (cannot happen unless all weights are 1, handled above)
            events = _enqueue_axpby(rt, cur, cur, out, c0, 0.0, npix, events)
        cur = out
    return cur, events


# -- public functions -------------------------------------------------------------------------

def _prepare(height) -> np.ndarray:
    from .normals import _prepare_height  # the one validation of float height arrays
    height = _prepare_height(height)
    if not np.isfinite(height).all():  # (the normals kernels find these themselves)
        raise ValueError("height contains NaN or infinite values")
    return height


def filter_height(height, *, blur: float = 0.0, detail=None, flatten: float | None = None,
                  dequantize: bool = False, edge: str = "wrap", device=None) -> np.ndarray:
    """Apply the detail chain (dequantize, flatten, blur, detail bands) to a height map.

    This is the height :func:`heightnorm.height_to_normal` differentiates for the same options.

    Parameters
    ----------
    height : ndarray
        (H, W) float array (any float dtype; finite).
    blur : float
        Gaussian sigma in pixels (0: off). Radius ``int(4 * sigma + 0.5)`` as scipy.ndimage.
    detail : sequence of 4 floats, optional
        Band weights fine to large: ``h' = G8 + w0 (h - G1) + w1 (G1 - G2) + w2 (G2 - G4) +
        w3 (G4 - G8)`` (``G_s``: Gaussian of sigma ``s``). None or all ones: off.
    flatten : float, optional
        Subtract the Gaussian of this sigma (remove large-scale shading). None or 0: off.
    dequantize : bool
        Smooth the 8-bit staircase: each pixel moves by at most half a level (1/510).
    edge : {"wrap", "clamp", "mirror"}
        Pixels beyond the border, as for the normals (scipy modes "wrap", "nearest", "mirror").
    device : pyopencl.Device or str, optional
        OpenCL device (see :func:`heightnorm.cl.runtime.resolve_device`).

    Returns
    -------
    ndarray
        float32 (H, W) heights.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> h = np.zeros((9, 9), np.float32); h[4, 4] = 1
    >>> out = heightnorm.filter_height(h, blur=1.0)
    >>> round(float(out.sum()), 5), round(float(out[4, 4]), 4)
    (1.0, 0.1592)
    """
    settings = DetailSettings(blur, detail, flatten, dequantize)
    check_choice("edge", edge, tuple(EDGES))
    height = _prepare(height)
    rt = get_runtime(device)
    out = np.empty(height.shape, np.float32)
    src = rt.input_buffer(height)
    dst = rt.output_buffer(out)
    result, events = enqueue_detail(rt, src, height.shape, settings, edge=edge)
    if result is src:
        return height.copy()
    copy = cl.enqueue_copy(rt.queue, dst, result, byte_count=out.nbytes, wait_for=events)
    rt.read_into(out, dst, wait_for=[copy])
    return out


def blur_height(height, *, sigma: float, edge: str = "wrap", device=None) -> np.ndarray:
    """Gaussian blur of a height map on the device (scipy.ndimage.gaussian_filter's kernel).

    Parameters
    ----------
    height : ndarray
        (H, W) float array (any float dtype; finite).
    sigma : float
        Standard deviation in pixels, 0 <= sigma <= 1000; weights ``exp(-k^2 / (2 sigma^2))``
        for ``|k| <= int(4 * sigma + 0.5)``, normalised to sum 1.
    edge : {"wrap", "clamp", "mirror"}
        scipy modes "wrap", "nearest" and "mirror" (reflection about the border pixel).
    device : pyopencl.Device or str, optional
        OpenCL device.

    Returns
    -------
    ndarray
        float32 (H, W).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> h = np.full((5, 7), 0.25, np.float32)
    >>> bool(np.allclose(heightnorm.blur_height(h, sigma=3.0), 0.25))
    True
    """
    return filter_height(height, blur=check_sigma("sigma", sigma, maximum=MAX_SIGMA), edge=edge,
                         device=device)
