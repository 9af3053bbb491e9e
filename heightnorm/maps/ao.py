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

Algorithm: line sweeps (after Timonen 2013): for each direction the image is covered by parallel
lines one pixel apart; samples on a line are linear interpolations across it and give their
occlusion to the two pixels they lie between. Each sample's horizon is the exact maximum slope
over every sample within the radius behind it, taken by brute force but SIMD across lines: a
work-item sweeps 3 x 8 adjacent lines in lockstep (8-float vectors; 2 x 16 on AVX-512), whose
samples at a step are contiguous in an image laid out with the lines' minor axis contiguous,
keeping the window in a private ring. An even number of directions comes in opposite pairs, and
(for radii up to a quarter of the shorter side) one sweep gives both (the horizons behind each
sample and ahead of it, on the same lines: each segment's slope is computed once for both).
O(pixels x directions x radius), branch-free; about 14x faster than the previous O(log radius)
hull sweep (:mod:`heightnorm.maps.ao_hull`, kept for the benchmark and the tests) at radius 64
on an AVX2 CPU, and equal to it within float rounding (the tests compare with it, with a
brute-force float64 sweep of the same samples and with a float64 ray-marching reference).
"""

from __future__ import annotations

import math
from typing import NamedTuple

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
#: Largest accepted radius (each sweep work-item keeps two private rings of RING_SIZE vectors
#: per group of lines, RING_SIZE about the radius in steps: 200 KB at 1024 with 3 x 8 lanes).
MAX_AO_RADIUS = 1024.0
#: Largest accepted number of directions.
MAX_AO_DIRECTIONS = 1024
#: Side of the square tile one work-item of the transpose and finish kernels takes (2 x 2 of
#: the 8 x 8 in-register transposes of kernels/maps/ao.cl, TILE_BLOCKS there).
BLOCK = 16
#: Work-items (each LANES lines) per work-group of the sweep kernel: small, so that a launch
#: has many work-groups to balance over the cores (diagonal lines differ in length).
SWEEP_GROUP = 4
#: Vectors of LANES adjacent lines that one sweep work-item walks in lockstep (a band), by
#: LANES: three 8-float vectors (24 lines) on AVX2, where a band's private rings then take
#: 15 KB at radius 64 and the window loop has 3 x 2 independent chains; two 16-float vectors
#: on AVX-512 (the same rings' bytes with 32 lines).
SWEEP_GROUPS = {4: 2, 8: 3, 16: 2}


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


def pairs_opposite_directions(directions: int, radius: float, rows: int, cols: int) -> bool:
    """Whether one sweep serves each opposite pair of directions (k and k + directions / 2):
    for an even number of directions and a radius of at most a quarter of the shorter side. A
    paired sweep walks each line ``radius`` steps further and keeps a second ring, which costs
    more than the shared work saves once the lines are not much longer than the radius (at
    1024^2 and radius 1024 it was 0.85x of single sweeps on an AVX2 CPU)."""
    return directions % 2 == 0 and 4 * radius <= min(rows, cols)


def sweep_count(directions: int, paired: bool) -> int:
    """How many line sweeps ``directions`` azimuths take: one per opposite pair when ``paired``
    (the first ``directions / 2`` of :func:`sweep_directions`), else one each."""
    return directions // 2 if paired else directions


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
    # An even number of directions comes in opposite pairs (k and k + directions / 2): one
    # sweep along the first of a pair can give the horizons of both (PAIRED in the kernel).
    paired = pairs_opposite_directions(directions, radius, rows, cols)
    sweeps = plan[:sweep_count(directions, paired)]
    longest = max(_radius_steps(radius, ux, uy) for ux, uy in sweeps)
    groups = SWEEP_GROUPS[lanes]
    defines = (f"RING_SIZE={_ring_size(longest)}", f"LANES={lanes}", f"GROUPS={groups}",
               f"PAIRED={int(paired)}")
    sweep = rt.kernel("maps/ao", "ao_sweep", defines)
    # Each sweep needs its lines' minor axis contiguous: directions closer to the rows (x-major)
    # run on the transposed image, whose rows are the image's columns, and add into a
    # transposed accumulator that the finish pass reads transposed.
    rows_major = any(abs(ux) >= abs(uy) for ux, uy in sweeps)
    columns_major = any(abs(ux) < abs(uy) for ux, uy in sweeps)
    acc = rt.reusable_buffer("ao-acc", nbytes)
    acc_t = rt.reusable_buffer("ao-acc-t", nbytes) if rows_major else acc
    src_t = rt.reusable_buffer("ao-src-t", nbytes) if rows_major else src
    events = []
    if columns_major:
        events.append(cl.enqueue_fill_buffer(rt.queue, acc, np.float32(0), 0, nbytes))
    if rows_major:
        events.append(cl.enqueue_fill_buffer(rt.queue, acc_t, np.float32(0), 0, nbytes))
        events.append(_transpose(rt, rt.kernel("maps/ao", "transpose", defines), src, src_t,
                                 cols, rows))
    for ux, uy in sweeps:
        lines = sweep_lines(ux, uy, rows, cols)
        heights, sums = (src_t, acc_t) if lines.x_major else (src, acc)
        radius_steps = _radius_steps(radius, ux, uy)
        bands = -(-lines.count // (lanes * groups))
        for parity in (0, 1):
            items = (bands - parity + 1) // 2
            if items <= 0:
                continue
            sweep.set_args(heights, sums, np.int32(lines.na), np.int32(lines.nb),
                           np.int32(EDGES[edge]), np.float32(scale), np.int32(lines.a_sign),
                           np.float32(lines.minor_step), np.float32(lines.phase),
                           np.float32(lines.step_length), np.int32(radius_steps),
                           np.int32(lines.first), np.int32(bands), np.int32(parity))
            size = SWEEP_GROUP
            events = [cl.enqueue_nd_range_kernel(rt.queue, sweep, (-(-items // size) * size,),
                                                 (size,), wait_for=events)]
    finish = rt.kernel("maps/ao", "ao_finish", defines)
    finish.set_args(src, acc, acc_t, dst, np.int32(cols), np.int32(rows), np.int32(EDGES[edge]),
                    np.float32(scale), np.float32(2.0 / directions),
                    np.int32(columns_major), np.int32(rows_major))
    events = [cl.enqueue_nd_range_kernel(rt.queue, finish, _block_grid(cols, rows), None,
                                         wait_for=events)]
    rt.read_into(out, dst, wait_for=events)
    return out


class SweepLines(NamedTuple):
    """The parallel lines, one pixel apart, that cover the image for one direction.

    A line walks the major axis (``x_major``: the columns' index, else the rows'), one pixel
    per step from major index 0 (``a_sign`` 1) or ``na - 1`` (-1), and is at minor position
    ``line + phase + minor_step * k`` at step k, for the integer lines ``first`` ..
    ``first + count - 1``. The phase anchors the lines at whole minor positions in the
    image's middle, so that a direction and its opposite have the same lines and the
    transposed image the transposed lines.
    """

    x_major: bool
    na: int
    nb: int
    a_sign: int
    minor_step: float
    phase: float
    step_length: float
    first: int
    count: int


def sweep_lines(ux: float, uy: float, rows: int, cols: int) -> SweepLines:
    """The lines of direction (ux, uy) over a (rows, cols) image (see :class:`SweepLines`)."""
    x_major = abs(ux) >= abs(uy)
    major, minor = (ux, uy) if x_major else (uy, ux)
    na, nb = (cols, rows) if x_major else (rows, cols)
    minor_step = float(np.float32(minor / abs(major)))
    # The lines pass whole minor positions at the middle major index (its lower one for even
    # sizes): a direction and its opposite walk the same lines, the transposed image has the
    # transposed lines, and the diagonals' samples fall on pixels.
    middle = (na - 1) // 2
    centre = -minor_step * (middle if major > 0 else na - 1 - middle)
    # Every line that comes within one pixel of the image: minor positions in (-1, nb) at
    # some step (one line more than for phase 0).
    drift = math.ceil(abs(minor_step) * (na - 1) - 1e-9)
    first = (-1 - drift if minor_step > 0 else -1) - 1
    last = nb if minor_step > 0 else nb + drift
    return SweepLines(x_major, na, nb, 1 if major > 0 else -1, minor_step,
                      centre - math.floor(centre), 1.0 / abs(major), first, last - first + 1)


def _radius_steps(radius: float, ux: float, uy: float) -> int:
    """Steps of one pixel along the major axis within ``radius`` pixels (at least 1)."""
    step_length = 1.0 / max(abs(ux), abs(uy))
    return max(1, math.floor(radius / step_length + 1e-9))


def _ring_size(radius_steps: int) -> int:
    """The sweep's ring length: ``radius_steps + 2`` (the window and the sample before it)
    rounded up to a multiple of 16, so that nearby radii share one build."""
    return -(-(radius_steps + 2) // 16) * 16


def sweep_lanes(device) -> int:
    """Lines per work-item of the sweep: 16 where the device has 512-bit vectors (AVX-512),
    8 otherwise (AVX2 CPUs and GPUs, where the lanes are simply a loop each work-item runs)."""
    try:
        preferred = int(device.preferred_vector_width_float)
    except (AttributeError, cl.Error):
        preferred = 8
    return 16 if preferred >= 16 else 8


def _block_grid(cols: int, rows: int) -> tuple[int, int]:
    """The global size of a kernel whose work-items each take one BLOCK x BLOCK block."""
    return -(-cols // BLOCK), -(-rows // BLOCK)


def _transpose(rt, kernel, src, dst, cols: int, rows: int):
    """Enqueue dst = src.T for a (rows, cols) float32 ``src`` (in order after what the queue
    holds)."""
    kernel.set_args(src, dst, np.int32(cols), np.int32(rows))
    return cl.enqueue_nd_range_kernel(rt.queue, kernel, _block_grid(cols, rows), None)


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
