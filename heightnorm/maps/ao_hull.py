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
    _check_directions,
    check_real,
    check_strength,
    sweep_directions,
    sweep_lines,
)
from .normals import DEFAULT_STRENGTH, _prepare_height

__all__ = ["ambient_occlusion_hull"]

#: Work-items (lines) per work-group of the hull sweep.
SWEEP_GROUP = 32
#: Side of the transpose kernel's tiles (TILE in kernels/maps/ao_hull.cl).
TRANSPOSE_TILE = 16


def _transpose(rt, kernel, src, dst, cols: int, rows: int, add: bool, wait_for):
    """Enqueue dst = src.T (``add``: dst += src.T) for a (rows, cols) float32 src."""
    tile = TRANSPOSE_TILE
    kernel.set_args(src, dst, np.int32(cols), np.int32(rows), np.int32(add))
    return cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-cols // tile) * tile,
                                                         -(-rows // tile) * tile),
                                      (tile, tile), wait_for=wait_for)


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
        lines = sweep_lines(ux, uy, rows, cols)
        strides = (1, cols) if lines.x_major else (1, rows)
        heights, sums = (src, acc) if lines.x_major else (src_t, acc_t)
        radius_steps = max(1, math.floor(radius / lines.step_length + 1e-9))
        count = lines.count
        for parity in (0, 1):
            items = (count - parity + 1) // 2
            if items <= 0:
                continue
            sweep.set_args(heights, sums, np.int32(lines.na), np.int32(lines.nb),
                           np.int32(strides[0]), np.int32(strides[1]), np.int32(EDGES[edge]),
                           np.float32(scale), np.int32(lines.a_sign),
                           np.float32(lines.minor_step), np.float32(lines.phase),
                           np.float32(lines.step_length), np.int32(radius_steps),
                           np.int32(lines.first + parity), np.int32(count - parity))
            group = SWEEP_GROUP
            events = [cl.enqueue_nd_range_kernel(rt.queue, sweep, (-(-items // group) * group,),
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

