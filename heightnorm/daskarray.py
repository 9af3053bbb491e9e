"""Lazy normal maps of dask arrays: ``map_overlap`` with a halo as wide as the filter.

:func:`heightnorm.height_to_normal` and :func:`heightnorm.normal_map` hand dask arrays here. Each
block is computed by the ordinary OpenCL path on whichever worker runs it (threads share one
context per process; ``dask.distributed`` workers are separate processes, each making its own).
The result equals the in-memory result exactly: the array is padded by the halo with the edge
rule (wrap -> numpy "wrap", clamp -> "edge", mirror -> "reflect"), the padding is folded into the
outer chunks, every block then carries a halo on all sides, and each block crops its own halo
(``trim=False``; dask's own trimming picks the wrong axes when the channel axis changes).

dask is an optional dependency (``pip install heightnorm[dask]``), imported only here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["is_dask_array", "lazy_normals"]

_PAD_MODES = {"wrap": "wrap", "clamp": "edge", "mirror": "reflect"}


def is_dask_array(x) -> bool:
    """True for a dask array (checked without importing dask)."""
    return type(x).__module__.split(".", 1)[0] == "dask" and hasattr(x, "map_overlap")


def _block(block: np.ndarray, *, halo: int, kind: str, options: dict) -> np.ndarray:
    """One block (with ``halo`` context on every side) -> its normals without the halo."""
    from .normals import height_to_normal, normal_map
    compute = height_to_normal if kind == "height" else normal_map
    out = compute(block, **options)
    return out[halo:out.shape[0] - halo, halo:out.shape[1] - halo]


def _even_out(chunks: tuple[int, ...], minimum: int) -> tuple[int, ...] | None:
    """Chunks along one axis with every chunk >= minimum (None if they already are)."""
    if min(chunks) >= minimum:
        return None
    total, size = sum(chunks), max(max(chunks), minimum)
    sizes = [size] * (total // size)
    rest = total % size
    if rest and (rest >= minimum or not sizes):
        sizes.append(rest)
    elif rest:
        sizes[-1] += rest
    return tuple(sizes)


def lazy_normals(x, *, kind: str, halo: int, edge: str, dtype, options: dict):
    """A lazy (H, W, 3) dask array of normals of the dask array ``x``.

    ``kind`` is "height" (``x`` is (H, W) heights, for height_to_normal) or "image" (``x`` is
    (H, W) or (H, W, C), for normal_map); ``options`` are that function's keyword arguments.
    """
    import dask.array as da

    if options.get("device") is not None and not isinstance(options["device"], str):
        raise TypeError("with dask arrays, device must be a spec string (workers pick their own "
                        "pyopencl.Device), not a pyopencl.Device")
    if x.ndim not in (2, 3) or (kind == "height" and x.ndim != 2):
        raise ValueError(f"expected a 2-D{' or 3-D' if kind == 'image' else ''} dask array, "
                         f"not shape {x.shape}")
    if 0 in x.shape:
        raise ValueError(f"the dask array has no pixels (shape {x.shape})")
    if x.ndim == 3:
        x = x.rechunk({2: -1})
    rows, cols = x.chunks[0], x.chunks[1]
    meta = np.empty((0, 0, 0), dtype=dtype)
    channel_axis = {} if x.ndim == 3 else {"new_axis": [2]}
    if len(rows) == 1 and len(cols) == 1:  # one block: the kernels handle the edges themselves
        return x.map_blocks(_block, halo=0, kind=kind, options=options, dtype=dtype, meta=meta,
                            chunks=(rows, cols, (3,)), **channel_axis)
    fix = {axis: c for axis, c in ((0, _even_out(rows, halo)), (1, _even_out(cols, halo)))
           if c is not None}
    if fix:
        x = x.rechunk(fix)
        rows, cols = x.chunks[0], x.chunks[1]
    pad = ((halo, halo), (halo, halo)) + (((0, 0),) if x.ndim == 3 else ())
    padded = da.pad(x, pad, mode=_PAD_MODES[edge])

    def fold(chunks):  # the pad joins the outer chunks, so every block gets a full halo
        if len(chunks) == 1:
            return (chunks[0] + 2 * halo,)
        return (chunks[0] + halo, *chunks[1:-1], chunks[-1] + halo)

    padded = padded.rechunk((fold(rows), fold(cols)) + ((x.shape[2],) if x.ndim == 3 else ()))
    depth = {0: halo, 1: halo, 2: 0} if x.ndim == 3 else {0: halo, 1: halo}
    return padded.map_overlap(
        _block, depth=depth, boundary="none", trim=False, halo=halo, kind=kind,
        options=options, dtype=dtype, meta=meta, chunks=(rows, cols, (3,)), **channel_axis)
