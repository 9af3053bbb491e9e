"""Typed kernel launches: scalar argument types declared once per kernel, and the one
interior/border split of an image.

Every ``enqueue_*`` function of heightnorm returns ``(buffer, events)``: the buffer that holds
its result once ``events`` have completed (pass them as the next stage's ``wait_for``).

A kernel whose footprint reaches ``rx`` columns and ``ry`` rows around each pixel runs as two
kinds of launch: the *interior*, whose footprint never leaves the image (no edge rule, so the
loops vectorise), and the *border* rectangles around it, which apply the edge rule. A kernel
family that computes ``lanes`` pixels per work-item takes an interior whose width is a multiple
of ``lanes``; the columns left over join the right-hand border.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import pyopencl as cl

from .runtime import Runtime

__all__ = ["Rect", "enqueue", "split_rects", "typed_kernel"]

#: (x, y, width, height) of a launch rectangle in pixels.
Rect = tuple[int, int, int, int]

_local = threading.local()


def typed_kernel(rt: Runtime, program: str, name: str, scalars: Sequence,
                 defines: tuple[str, ...] = ()) -> cl.Kernel:
    """This thread's kernel ``name`` of ``program`` with its argument types declared.

    ``scalars`` lists one entry per kernel argument: a numpy scalar type (``np.int32``,
    ``np.float32``) for a value, None for a buffer; values passed to ``set_args`` are then
    converted by pyopencl, so launches pass plain Python numbers. Declared once per kernel
    object (kernels are per thread, see :meth:`Runtime.kernel`).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.cl.runtime import get_runtime
    >>> k = typed_kernel(get_runtime(), "maps/filters", "axpby",
    ...                  (None, None, None, np.float32, np.float32))
    >>> k is typed_kernel(get_runtime(), "maps/filters", "axpby",
    ...                   (None, None, None, np.float32, np.float32))
    True
    """
    cache = getattr(_local, "kernels", None)
    if cache is None:
        cache = _local.kernels = {}
    key = (id(rt), program, name, tuple(defines), rt.path_defines())  # as Runtime.kernel
    entry = cache.get(key)
    if entry is None or entry[1] != tuple(scalars):
        kernel = rt.kernel(program, name, defines)
        kernel.set_scalar_arg_dtypes(list(scalars))
        entry = cache[key] = (kernel, tuple(scalars))
    return entry[0]


def enqueue(rt: Runtime, kernel: cl.Kernel, args: Sequence, global_size, local_size=None, *,
            offset=None, wait_for=None) -> cl.Event:
    """Set ``args`` (converted by the kernel's declared types) and launch it on ``rt.queue``."""
    kernel.set_args(*args)
    return cl.enqueue_nd_range_kernel(rt.queue, kernel, tuple(global_size),
                                      None if local_size is None else tuple(local_size),
                                      global_work_offset=None if offset is None else tuple(offset),
                                      wait_for=wait_for)


def split_rects(width: int, height: int, rx: int, ry: int, *,
                lanes: int = 1) -> tuple[Rect | None, list[Rect]]:
    """The interior and border rectangles of a ``width`` x ``height`` image.

    The interior is the rectangle of pixels whose footprint (``rx`` columns and ``ry`` rows on
    each side) stays inside the image, its width cut to a multiple of ``lanes``; None where
    there is none. The borders cover every other pixel once, the interior's leftover columns
    included; none is empty.

    Examples
    --------
    >>> split_rects(10, 6, 1, 1)
    ((1, 1, 8, 4), [(0, 0, 10, 1), (0, 5, 10, 1), (0, 1, 1, 4), (9, 1, 1, 4)])
    >>> split_rects(12, 4, 1, 0, lanes=8)
    ((1, 0, 8, 4), [(0, 0, 1, 4), (9, 0, 3, 4)])
    >>> split_rects(2, 2, 1, 1)
    (None, [(0, 0, 2, 2)])
    """
    if width <= 2 * rx or height <= 2 * ry:
        return None, [(0, 0, width, height)]
    inner = width - 2 * rx
    inner -= inner % lanes
    borders = [(0, 0, width, ry), (0, height - ry, width, ry),
               (0, ry, rx, height - 2 * ry), (rx + inner, ry, width - rx - inner, height - 2 * ry)]
    borders = [b for b in borders if b[2] > 0 and b[3] > 0]
    interior = (rx, ry, inner, height - 2 * ry) if inner > 0 else None
    return interior, borders
