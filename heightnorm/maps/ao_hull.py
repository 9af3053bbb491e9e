"""The first ambient occlusion kernel (kernels/maps/ao_hull.cl): exact Timonen-style line sweeps
with block/undo convex hulls, O(pixels x directions x log radius), one scalar line per
work-item. Superseded by the SIMD sweep in :mod:`heightnorm.maps.ao` (same samples, same
horizons); kept as the benchmark's A/B baseline and as a cross-check in tests/test_ao.py.
"""

from __future__ import annotations

import math

import numpy as np
import pyopencl as cl

from ..cl.constants import EDGES
from ..cl.runtime import get_runtime, host_empty
from ..validate import check_choice
from .ao import (
    DEFAULT_AO_DIRECTIONS,
    DEFAULT_AO_RADIUS,
    MAX_AO_RADIUS,
    TRANSPOSE_TILE,
    _check_directions,
    _transpose,
    check_real,
    check_strength,
    sweep_directions,
)
from .normals import DEFAULT_STRENGTH, _prepare_height

__all__ = ["ambient_occlusion_hull"]

#: Work-items (lines) per work-group of the hull sweep.
SWEEP_GROUP = 32


def _hull_size(radius_steps: int) -> int:
    size = 4
    while size < radius_steps + 2:
        size *= 2
    return size


def ambient_occlusion_hull(height, *, strength: float = DEFAULT_STRENGTH,
                           radius: float = DEFAULT_AO_RADIUS,
                           directions: int = DEFAULT_AO_DIRECTIONS, edge: str = "wrap",
                           device=None) -> np.ndarray:
    """The previous kernel (exact block/undo hulls, one scalar line per work-item): the
    benchmark's A/B baseline and a cross-check in the tests. Same parameters and result as
    :func:`heightnorm.ambient_occlusion`."""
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
    hull = _hull_size(math.floor(radius))
    defines = (f"HULL_SIZE={hull}", f"TILE={TRANSPOSE_TILE}")
    sweep = rt.kernel("maps/ao_hull", "ao_sweep", defines)
    transpose = rt.kernel("maps/ao_hull", "transpose", defines)
    acc = rt.scratch_buffer(nbytes)
    events = [cl.enqueue_fill_buffer(rt.queue, acc, np.float32(0), 0, nbytes)]
    plan = sweep_directions(directions)
    # Directions closer to the columns sweep the transposed image (contiguous lines).
    columns = any(abs(uy) > abs(ux) for ux, uy in plan)
    if columns:
        src_t, acc_t = rt.scratch_buffer(nbytes), rt.scratch_buffer(nbytes)
        events.append(cl.enqueue_fill_buffer(rt.queue, acc_t, np.float32(0), 0, nbytes))
        events.append(_transpose(rt, transpose, src, src_t, cols, rows, False, events[:1]))
    for ux, uy in plan:
        x_major = abs(ux) >= abs(uy)
        major, minor = (ux, uy) if x_major else (uy, ux)
        na, nb = (cols, rows) if x_major else (rows, cols)
        strides = (1, cols) if x_major else (1, rows)
        heights, sums = (src, acc) if x_major else (src_t, acc_t)
        minor_step = minor / abs(major)
        step_length = 1.0 / abs(major)
        radius_steps = max(1, math.floor(radius / step_length + 1e-9))
        # Lines passing minor position `line` at the first major index cover every pixel
        # they come within one pixel of; these are all the lines that reach the image.
        drift = math.ceil(abs(minor_step) * (na - 1) - 1e-9)
        first = -1 - drift if minor_step > 0 else -1
        last = nb if minor_step > 0 else nb + drift
        count = last - first + 1
        for parity in (0, 1):
            lines = (count - parity + 1) // 2
            if lines <= 0:
                continue
            sweep.set_args(heights, sums, np.int32(na), np.int32(nb), np.int32(strides[0]),
                           np.int32(strides[1]), np.int32(EDGES[edge]), np.float32(scale),
                           np.int32(1 if major > 0 else -1), np.float32(minor_step),
                           np.float32(step_length), np.int32(radius_steps),
                           np.int32(first + parity), np.int32(count - parity))
            group = SWEEP_GROUP
            events = [cl.enqueue_nd_range_kernel(rt.queue, sweep, (-(-lines // group) * group,),
                                                 (group,), wait_for=events)]
    if columns:
        events = [_transpose(rt, transpose, acc_t, acc, rows, cols, True, events)]
    finish = rt.kernel("maps/ao_hull", "ao_finish", defines)
    finish.set_args(src, acc, dst, np.int32(cols), np.int32(rows), np.int32(EDGES[edge]),
                    np.float32(scale), np.float32(2.0 / directions))
    events = [cl.enqueue_nd_range_kernel(rt.queue, finish, (cols, rows), None,
                                         wait_for=events)]
    rt.read_into(out, dst, wait_for=events)
    return out

