"""Lazy normal maps of dask arrays: ``map_overlap`` with a halo as wide as the filter.

:func:`heightnorm.height_to_normal` and :func:`heightnorm.normal_map` hand dask arrays here. Each
block is computed by the ordinary OpenCL path on whichever worker runs it (threads share one
context per process; ``dask.distributed`` workers are separate processes, each making its own).
The result equals the in-memory result exactly (see :func:`lazy_normals` for how the borders are
handled); each block crops its own overlap (``trim=False``: dask's own trimming picks the wrong
axes when the channel axis changes, and ``meta=`` keeps dask from probing with empty arrays).

dask is an optional dependency (``pip install "heightnorm[dask]"``), required through
:func:`heightnorm._optional.require` when a dask array arrives.
"""

from __future__ import annotations

import numpy as np

from .._optional import require

__all__ = ["is_dask_array", "lazy_normals"]

def is_dask_array(x) -> bool:
    """True for a dask array (checked without importing dask)."""
    return type(x).__module__.split(".", 1)[0] == "dask" and hasattr(x, "map_overlap")


def _block(block: np.ndarray, *, halo: tuple[int, int], wrap: bool, kind: str, settings,
           device, block_info=None) -> np.ndarray:
    """One block with its overlap -> the normals of the block itself.

    ``halo`` is the overlap depth along rows and columns (0 where the axis is one chunk). With
    wrap every side got that overlap (periodic); otherwise the sides at the array's border got
    none, and the kernels apply the edge rule there.
    """
    from ..maps.normals import normals_from_height, packed_from_image
    compute = normals_from_height if kind == "height" else packed_from_image
    out = compute(block, settings, device=device)
    location = block_info[0]["chunk-location"] if block_info else (0, 0)
    counts = block_info[0]["num-chunks"] if block_info else (1, 1)
    crop = []
    for axis in (0, 1):
        depth = halo[axis]
        first = depth if (wrap or location[axis] > 0) else 0
        last = depth if (wrap or location[axis] < counts[axis] - 1) else 0
        crop.append(slice(first, out.shape[axis] - last))
    return out[crop[0], crop[1]]


def _even_out(chunks: tuple[int, ...], minimum: int) -> tuple[int, ...]:
    """Chunks along one axis, each at least ``minimum`` long (one chunk if the axis is shorter)."""
    if min(chunks) >= minimum:
        return chunks
    total, size = sum(chunks), max(max(chunks), minimum)
    sizes = [size] * (total // size)
    rest = total % size
    if rest and (rest >= minimum or not sizes):
        sizes.append(rest)
    elif rest:
        sizes[-1] += rest
    return tuple(sizes)


def lazy_normals(x, *, kind: str, settings, device=None):
    """A lazy (H, W, 3) dask array of normals of the dask array ``x``.

    ``kind`` is "height" (``x`` is (H, W) heights, for height_to_normal: float normals) or
    "image" (``x`` is (H, W) or (H, W, C), for normal_map: packed at ``settings.output.bits``);
    ``settings`` is the :class:`heightnorm.settings.MapSettings` of the call, whose ``halo`` is
    the context in pixels every output pixel depends on.

    Along an axis that is one chunk there is no overlap: the kernels see the whole axis and
    apply the edge rule themselves. Along the others, blocks overlap by ``halo``; at the array's
    border wrap takes the rows of the other end (dask's "periodic"), while clamp and mirror
    take nothing (``boundary="none"``) so the kernels apply the rule at the true border.
    """
    require("dask.array", extra="dask")
    if device is not None and not isinstance(device, str):
        raise TypeError("with dask arrays, device must be a spec string (workers pick their own "
                        "pyopencl.Device), not a pyopencl.Device")
    if x.ndim not in (2, 3) or (kind == "height" and x.ndim != 2):
        raise ValueError(f"expected a 2-D{' or 3-D' if kind == 'image' else ''} dask array, "
                         f"not shape {x.shape}")
    halo, edge = settings.halo, settings.normals.edge
    dtype = np.float32 if kind == "height" else {8: np.uint8, 16: np.uint16,
                                                  32: np.float32}[settings.output.bits]
    if 0 in x.shape:
        raise ValueError(f"the dask array has no pixels (shape {x.shape})")
    if x.ndim == 3:
        x = x.rechunk({2: -1})
    x = x.rechunk({0: _even_out(x.chunks[0], halo), 1: _even_out(x.chunks[1], halo)})
    rows, cols = x.chunks[0], x.chunks[1]
    depth = (halo if len(rows) > 1 else 0, halo if len(cols) > 1 else 0)
    wrap = edge == "wrap"
    boundary = "periodic" if wrap else "none"
    meta = np.empty((0, 0, 0), dtype=dtype)
    return x.map_overlap(
        _block, depth={0: depth[0], 1: depth[1], **({2: 0} if x.ndim == 3 else {})},
        boundary={0: boundary, 1: boundary, **({2: "none"} if x.ndim == 3 else {})},
        trim=False, halo=depth, wrap=wrap, kind=kind, settings=settings, device=device,
        dtype=dtype, meta=meta,
        chunks=(rows, cols, (3,)), **({} if x.ndim == 3 else {"new_axis": [2]}))
