"""Ambient occlusion and cavity of a height field (kernels/maps/ao.cl), on the device.

Definition. Heights ``h`` are in the units of :func:`heightnorm.height_to_normal`: the surface is
``z = strength * h`` pixels high over the pixel grid, the same relief the normal map made with
that strength shows. The ambient occlusion of a pixel is the cosine-weighted fraction of the
hemisphere around its surface normal that the height field does not block within ``radius``
pixels (horizontal distance):

    ao = (1 / pi) * integral over the hemisphere of V(w) * max(0, n . w) dw,

1 where nothing occludes (a flat or tilted plane), 0 at the bottom of an infinitely deep hole.
In each of ``directions`` equally spaced azimuths ``phi`` the horizon is the highest elevation
``e(phi)`` of the surface seen within the radius (and never below the tangent plane); over a flat
base this is ``ao = (1 / 2 pi) * integral of cos^2 e(phi) dphi``, so the centre of a cylindrical
pit of radius R and depth D reads ``R^2 / (R^2 + D^2)``. For a tilted normal every half slice
adds the exact cosine-weighted integral between the zenith and its horizon (Jimenez et al.'s
"ground-truth AO" slice integral, which is linear in the normal).

Algorithm: line sweeps (after Timonen 2013): for each direction the image is covered by
parallel lines one pixel apart; samples on a line are linear interpolations across it and give
their occlusion to the two pixels they lie between. Each sample's horizon is the exact maximum
slope over every sample within the radius behind it, taken by brute force but SIMD across
lines: a work-item sweeps 4 x 8 adjacent lines in lockstep (8-float vectors, 16 on AVX-512),
whose samples at a step are contiguous in an image laid out with the lines' minor axis
contiguous, keeping the window in a private ring. O(pixels x directions x radius), branch-free;
about 6x faster than the previous O(log radius) hull sweep (:mod:`heightnorm.maps.ao_hull`,
kept for the benchmark and the tests) at radius 64 on an AVX2 CPU, and equal to it within float
rounding (the tests compare with it, with a brute-force float64 sweep of the same samples and
with a float64 ray-marching reference).
"""

from __future__ import annotations

import math

import numpy as np
import pyopencl as cl

from ..cl.constants import EDGES
from ..cl.runtime import get_runtime, host_empty
from ..validate import check_choice
from .normals import DEFAULT_STRENGTH, _prepare_height

__all__ = ["DEFAULT_AO_DIRECTIONS", "DEFAULT_AO_RADIUS", "DEFAULT_CAVITY_RADIUS", "MAX_AO_RADIUS",
           "ambient_occlusion", "cavity"]

#: Default reach of the occlusion search, pixels.
DEFAULT_AO_RADIUS = 64.0
#: Default number of azimuths (equally spaced over 360 degrees, the first along +x).
DEFAULT_AO_DIRECTIONS = 16
#: Default reach of :func:`cavity`, pixels: only crevices a few pixels wide darken.
DEFAULT_CAVITY_RADIUS = 4.0
#: Largest accepted radius (each sweep work-item keeps a private ring of 2 x RING_SIZE vectors
#: per group of lines, RING_SIZE the power of two above the radius: 512 KB at 1024 with 8 lanes).
MAX_AO_RADIUS = 1024.0
#: Largest accepted number of directions.
MAX_AO_DIRECTIONS = 1024
#: Side of the transpose kernel's tiles (TILE in kernels/maps/ao.cl).
TRANSPOSE_TILE = 16
#: Work-items (each LANES lines) per work-group of the sweep kernel: small, so that a launch
#: has many work-groups to balance over the cores (diagonal lines differ in length).
SWEEP_GROUP = 4
#: Vectors of LANES adjacent lines that one sweep work-item walks in lockstep (a band).
SWEEP_GROUPS = 4


def check_real(name: str, value, *, low: float, high: float) -> float:
    """``value`` as a float in [low, high], else a TypeError/ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a real number, not {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number) or not low <= number <= high:
        raise ValueError(f"{name} must be a finite number from {low:g} to {high:g}, "
                         f"not {value!r}")
    return number


def check_strength(strength) -> float:
    return check_real("strength", strength, low=-1e6, high=1e6)


def _check_directions(directions) -> int:
    if isinstance(directions, bool) or not isinstance(directions, (int, np.integer)) \
            or not 1 <= directions <= MAX_AO_DIRECTIONS:
        raise ValueError(f"directions must be an integer from 1 to {MAX_AO_DIRECTIONS}, "
                         f"not {directions!r}")
    return int(directions)


def sweep_directions(directions: int) -> list[tuple[float, float]]:
    """The unit directions (x right, y down) of the sweeps: ``2 pi k / directions``."""
    out = []
    for k in range(directions):
        angle = 2 * math.pi * k / directions
        # Exact zeros along the axes (cos(pi / 2) is 6e-17, not 0).
        out.append(tuple(0.0 if abs(c) < 1e-12 else c for c in (math.cos(angle),
                                                               math.sin(angle))))
    return out


def ambient_occlusion(height, *, strength: float = DEFAULT_STRENGTH,
                      radius: float = DEFAULT_AO_RADIUS, directions: int = DEFAULT_AO_DIRECTIONS,
                      edge: str = "wrap", device=None) -> np.ndarray:
    """Horizon-based ambient occlusion of a height field, 1 where nothing occludes.

    Parameters
    ----------
    height : ndarray
        (H, W) float array of heights (finite), the units of :func:`height_to_normal`; apply
        :func:`heightnorm.filter_height` first for the detail controls.
    strength : float
        Heights are ``strength * height`` pixels tall (default 8, as the normal map's).
        Negative inverts the relief.
    radius : float
        Occluders count within this horizontal distance in pixels, 1 to 1024 (default 64).
    directions : int
        Azimuths sampled, equally spaced over 360 degrees, 1 to 1024 (default 16).
    edge : {"wrap", "clamp", "mirror"}
        Heights beyond the border, as for the normals (wrap: the texture tiles).
    device : pyopencl.Device or str, optional
        OpenCL device.

    Returns
    -------
    ndarray
        float32 (H, W) in [0, 1]: the cosine-weighted unblocked fraction of the hemisphere
        around the surface normal (see :mod:`heightnorm.maps.ao` for the exact definition).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> float(heightnorm.ambient_occlusion(np.zeros((16, 16), np.float32)).min())
    1.0
    """
    scale = check_strength(strength)
    radius = check_real("radius", radius, low=1.0, high=MAX_AO_RADIUS)
    directions = _check_directions(directions)
    check_choice("edge", edge, tuple(EDGES))
    h = _prepare_height(height)
    if not np.isfinite(h).all():
        raise ValueError("height contains NaN or infinite values")
    rows, cols = h.shape
    rt = get_runtime(device)
    out = host_empty((rows, cols), np.float32)
    src = rt.input_buffer(h)
    dst = rt.output_buffer(out)
    nbytes = rows * cols * 4
    lanes = sweep_lanes(rt.device)
    plan = sweep_directions(directions)
    longest = max(_radius_steps(radius, ux, uy) for ux, uy in plan)
    defines = (f"RING_SIZE={_ring_size(longest)}", f"LANES={lanes}", f"GROUPS={SWEEP_GROUPS}",
               f"TILE={TRANSPOSE_TILE}")
    sweep = rt.kernel("maps/ao", "ao_sweep", defines)
    transpose = rt.kernel("maps/ao", "transpose", defines)
    acc = rt.scratch_buffer(nbytes)
    events = [cl.enqueue_fill_buffer(rt.queue, acc, np.float32(0), 0, nbytes)]
    # Each sweep needs its lines' minor axis contiguous: directions closer to the rows (x-major)
    # run on the transposed image, whose rows are the image's columns.
    rows_major = any(abs(ux) >= abs(uy) for ux, uy in plan)
    if rows_major:
        src_t, acc_t = rt.scratch_buffer(nbytes), rt.scratch_buffer(nbytes)
        events.append(cl.enqueue_fill_buffer(rt.queue, acc_t, np.float32(0), 0, nbytes))
        events.append(_transpose(rt, transpose, src, src_t, cols, rows, False, events[:1]))
    for ux, uy in plan:
        x_major = abs(ux) >= abs(uy)
        major, minor = (ux, uy) if x_major else (uy, ux)
        na, nb = (cols, rows) if x_major else (rows, cols)
        heights, sums = (src_t, acc_t) if x_major else (src, acc)
        minor_step = minor / abs(major)
        step_length = 1.0 / abs(major)
        radius_steps = _radius_steps(radius, ux, uy)
        # Lines passing minor position `line` at the first major index cover every pixel
        # they come within one pixel of; these are all the lines that reach the image.
        drift = math.ceil(abs(minor_step) * (na - 1) - 1e-9)
        first = -1 - drift if minor_step > 0 else -1
        last = nb if minor_step > 0 else nb + drift
        bands = -(-(last - first + 1) // (lanes * SWEEP_GROUPS))
        for parity in (0, 1):
            items = (bands - parity + 1) // 2
            if items <= 0:
                continue
            sweep.set_args(heights, sums, np.int32(na), np.int32(nb), np.int32(EDGES[edge]),
                           np.float32(scale), np.int32(1 if major > 0 else -1),
                           np.float32(minor_step), np.float32(step_length),
                           np.int32(radius_steps), np.int32(first), np.int32(bands),
                           np.int32(parity))
            size = SWEEP_GROUP
            events = [cl.enqueue_nd_range_kernel(rt.queue, sweep, (-(-items // size) * size,),
                                                 (size,), wait_for=events)]
    if rows_major:
        events = [_transpose(rt, transpose, acc_t, acc, rows, cols, True, events)]
    finish = rt.kernel("maps/ao", "ao_finish", defines)
    finish.set_args(src, acc, dst, np.int32(cols), np.int32(rows), np.int32(EDGES[edge]),
                    np.float32(scale), np.float32(2.0 / directions))
    events = [cl.enqueue_nd_range_kernel(rt.queue, finish, (cols, rows), None,
                                         wait_for=events)]
    rt.read_into(out, dst, wait_for=events)
    return out


def _radius_steps(radius: float, ux: float, uy: float) -> int:
    """Steps of one pixel along the major axis within ``radius`` pixels (at least 1)."""
    step_length = 1.0 / max(abs(ux), abs(uy))
    return max(1, math.floor(radius / step_length + 1e-9))


def _ring_size(radius_steps: int) -> int:
    """The sweep's ring length: the smallest power of two above ``radius_steps``."""
    size = 2
    while size <= radius_steps:
        size *= 2
    return size


def sweep_lanes(device) -> int:
    """Lines per work-item of the sweep: 16 where the device has 512-bit vectors (AVX-512),
    8 otherwise (AVX2 CPUs and GPUs, where the lanes are simply a loop each work-item runs)."""
    try:
        preferred = int(device.preferred_vector_width_float)
    except (AttributeError, cl.Error):
        preferred = 8
    return 16 if preferred >= 16 else 8


def _transpose(rt, kernel, src, dst, cols: int, rows: int, add: bool, wait_for):
    """Enqueue dst = src.T (``add``: dst += src.T) for a (rows, cols) float32 src."""
    tile = TRANSPOSE_TILE
    kernel.set_args(src, dst, np.int32(cols), np.int32(rows), np.int32(add))
    return cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-cols // tile) * tile,
                                                         -(-rows // tile) * tile),
                                      (tile, tile), wait_for=wait_for)


def cavity(height, *, strength: float = DEFAULT_STRENGTH, radius: float = DEFAULT_CAVITY_RADIUS,
           directions: int = DEFAULT_AO_DIRECTIONS, edge: str = "wrap",
           device=None) -> np.ndarray:
    """Cavity: ambient occlusion over a short radius, dark only in small crevices.

    What baking tools call cavity (short-ray AO): :func:`ambient_occlusion` with ``radius``
    default 4 pixels. Same parameters and result range (1 = open).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> float(heightnorm.cavity(np.zeros((8, 8), np.float32)).max())
    1.0
    """
    return ambient_occlusion(height, strength=strength, radius=radius, directions=directions,
                             edge=edge, device=device)
