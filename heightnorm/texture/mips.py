"""Mipmaps of normal maps: unit vectors averaged, then renormalised, level by level.

Averaging packed bytes (or sRGB-decoding them) is wrong for a normal map; so is leaving the
averaged vectors short. Each level here averages the unit normals of the level above with a box
(2x2, area-weighted for odd sizes) or a Kaiser-windowed sinc filter, wrapping or clamping at the
edges, and renormalises. The lengths lost by averaging (the base level's normals averaged over
each texel's footprint) are what :func:`heightnorm.roughness_mips` turns into roughness.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..cl.constants import MIP_LANES
from ..maps.pack import unpack_normals
from ..validate import check_choice

__all__ = ["MIP_EDGES", "MIP_FILTERS", "as_unit_normals", "downsample", "mip_sizes",
           "mips_below_packed", "mips_of_unit", "normal_mips", "unit_normals_on_device"]

#: Mip filters: "box" averages each texel's footprint (2x2 for even sizes, area-weighted taps for
#: odd ones); "kaiser" is a Kaiser-windowed sinc three output texels wide (alpha 4, as NVIDIA
#: Texture Tools' default Kaiser filter), sharper, with small negative lobes.
MIP_FILTERS = ("box", "kaiser")
#: Texels beyond the border for filters wider than the footprint: wrap (tiling maps) or clamp.
MIP_EDGES = ("wrap", "clamp")

_KAISER_WIDTH = 3.0  # output texels
_KAISER_ALPHA = 4.0


def mip_sizes(height: int, width: int) -> list[tuple[int, int]]:
    """(height, width) of every level down to 1x1: each halves, rounded down, at least 1.

    Examples
    --------
    >>> from heightnorm.texture.mips import mip_sizes
    >>> mip_sizes(5, 8)
    [(5, 8), (2, 4), (1, 2), (1, 1)]
    """
    sizes = [(int(height), int(width))]
    while sizes[-1] != (1, 1):
        h, w = sizes[-1]
        sizes.append((max(1, h // 2), max(1, w // 2)))
    return sizes


@lru_cache(maxsize=256)
def _taps(n: int, m: int, filter: str, edge: str) -> tuple[np.ndarray, np.ndarray]:
    """Input indices and weights (m, T) that make ``m`` output texels from ``n`` input ones."""
    scale = n / m
    rows: list[list[tuple[int, float]]] = []
    for i in range(m):
        taps: dict[int, float] = {}
        if filter == "box" or n == m:
            lo, hi = i * scale, (i + 1) * scale
            for j in range(int(math.floor(lo)), int(math.ceil(hi))):
                weight = min(j + 1.0, hi) - max(float(j), lo)
                if weight > 0:
                    taps[j] = taps.get(j, 0.0) + weight
        else:
            centre = (i + 0.5) * scale
            reach = _KAISER_WIDTH / 2 * scale
            for j in range(int(math.floor(centre - reach)), int(math.ceil(centre + reach)) + 1):
                t = (j + 0.5 - centre) / scale
                if abs(t) >= _KAISER_WIDTH / 2:
                    continue
                window = np.i0(_KAISER_ALPHA * math.sqrt(1 - (2 * t / _KAISER_WIDTH) ** 2))
                weight = float(np.sinc(t) * window / np.i0(_KAISER_ALPHA))
                k = j % n if edge == "wrap" else min(max(j, 0), n - 1)
                taps[k] = taps.get(k, 0.0) + weight
        total = sum(taps.values())
        rows.append([(j, w / total) for j, w in sorted(taps.items())])
    width = max(len(r) for r in rows)
    index = np.zeros((m, width), np.intp)
    weight = np.zeros((m, width), np.float64)
    for i, r in enumerate(rows):
        for t, (j, w) in enumerate(r):
            index[i, t], weight[i, t] = j, w
    return index, weight


def _resample_axis(x: np.ndarray, m: int, axis: int, filter: str, edge: str) -> np.ndarray:
    n = x.shape[axis]
    if n == m:
        return x
    if filter == "box" and n == 2 * m:  # the common case: a plain 2-texel mean
        half = np.asarray(0.5, x.dtype)
        if axis == 0:
            return (x[0::2] + x[1::2]) * half
        return (x[:, 0::2] + x[:, 1::2]) * half
    index, weight = _taps(n, m, filter, edge)
    weight = weight.astype(x.dtype)
    out = None
    for t in range(index.shape[1]):
        if axis == 0:
            term = x[index[:, t]] * weight[:, t].reshape((m,) + (1,) * (x.ndim - 1))
        else:
            term = x[:, index[:, t]] * weight[:, t].reshape((1, m) + (1,) * (x.ndim - 2))
        out = term if out is None else out + term
    return out


def downsample(x: np.ndarray, size: tuple[int, int], *, filter: str = "box",
               edge: str = "wrap") -> np.ndarray:
    """Resample the first two axes of ``x`` to ``size`` (height, width) with a mip filter.

    No renormalisation: for unit vectors, see :func:`normal_mips`.

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.texture.mips import downsample
    >>> downsample(np.arange(4.0).reshape(2, 2), (1, 1))
    array([[1.5]])
    """
    check_choice("filter", filter, MIP_FILTERS)
    check_choice("edge", edge, MIP_EDGES)
    x = _resample_axis(x, size[1], 1, filter, edge)
    return _resample_axis(x, size[0], 0, filter, edge)


def _length(v: np.ndarray) -> np.ndarray:
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def _normalise(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (float32) and the lengths; zero vectors become (0, 0, 1). (0, 0, z)
    normalises to exactly (0, 0, 1): sqrt(z * z) is z in IEEE arithmetic."""
    v = v.astype(np.float32, copy=False)
    length = _length(v)
    zero = length == 0
    unit = v / np.where(zero, np.float32(1), length)[..., None]
    if zero.any():
        unit[zero] = (0.0, 0.0, 1.0)
    return unit, length


def as_unit_normals(normals, name: str = "normals") -> np.ndarray:
    """float32 (H, W, 3) unit normals from float unit normals or a packed integer map."""
    if not isinstance(normals, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(normals).__name__}")
    if normals.ndim != 3 or normals.shape[2] not in (2, 3, 4) or 0 in normals.shape:
        raise ValueError(f"{name} must be an (H, W, 3) array of unit normals (or a packed "
                         f"(H, W, 2-4) uint8/uint16 map), not shape {normals.shape}")
    if normals.dtype.kind == "u":
        if normals.shape[2] == 2 or normals.dtype.itemsize > 2:
            return unpack_normals(normals)
        scale = np.float32(2.0 / np.iinfo(normals.dtype).max)
        return _normalise(normals[..., :3] * scale - np.float32(1.0))[0]  # unpack_normals
    if normals.dtype.kind != "f":
        raise TypeError(f"{name} must be float unit normals or uint8/uint16 packed, not "
                        f"{normals.dtype}")
    _check_float_shape(normals, name)
    if not np.isfinite(normals).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return _normalise(normals)[0]


def _check_float_shape(normals: np.ndarray, name: str) -> None:
    if normals.shape[2] != 3:
        raise ValueError(f"{name}: float normals must be (H, W, 3), not shape {normals.shape}")


def normal_mips(normals, *, edge: str = "wrap", filter: str = "box",
                return_lengths: bool = False):
    """The full mip chain of a normal map, each level renormalised.

    Parameters
    ----------
    normals : ndarray
        (H, W, 3) float unit normals (renormalised here), or a packed uint8/uint16 map
        (unpacked with :func:`heightnorm.unpack_normals`).
    edge : {"wrap", "clamp"}
        Texels beyond the border, for filters wider than a texel's footprint: "wrap" for
        tiling maps (default), "clamp" repeats the border. The box filter stays inside.
    filter : {"box", "kaiser"}
        "box" (default): the mean over each texel's footprint, 2x2 for even sizes,
        area-weighted for odd ones. "kaiser": a Kaiser-windowed sinc, sharper.
    return_lengths : bool
        Also return, per level, the length of the level-0 unit normals averaged (with the same
        filter) over each texel's footprint: 1 where they agree, shorter where they spread.

    Returns
    -------
    list of ndarray, or (list, list)
        float32 (h, w, 3) unit normals per level, level 0 the input, each halving (rounded
        down, at least 1) to 1x1; with ``return_lengths``, also float32 (h, w) lengths in
        [0, 1] (level 0 all ones).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> flat = np.zeros((4, 6, 3), np.float32); flat[..., 2] = 1
    >>> [m.shape for m in heightnorm.normal_mips(flat)]
    [(4, 6, 3), (2, 3, 3), (1, 1, 3)]
    >>> float(heightnorm.normal_mips(flat)[-1][0, 0, 2])
    1.0
    """
    check_choice("edge", edge, MIP_EDGES)
    check_choice("filter", filter, MIP_FILTERS)
    return mips_of_unit(as_unit_normals(normals), edge=edge, filter=filter,
                        return_lengths=return_lengths)


def mips_of_unit(unit: np.ndarray, *, edge: str = "wrap", filter: str = "box",
                 return_lengths: bool = False, device=False):
    """:func:`normal_mips` of float32 unit normals already checked and normalised (by
    :func:`as_unit_normals`), without doing that again.

    ``device``: False (numpy), or None / an OpenCL device for the box chain of sizes that halve
    exactly at every level (powers of two), computed by kernels/texture/mips.cl.
    """
    sizes = mip_sizes(*unit.shape[:2])
    if filter == "box" and not return_lengths and device is not False and _halving(sizes):
        return _device_box_chain(unit, device)
    levels = [unit]
    lengths = [np.ones(unit.shape[:2], np.float32)]
    mean = unit.astype(np.float64) if return_lengths else None
    for size in sizes[1:]:
        unit = _normalise(downsample(unit, size, filter=filter, edge=edge))[0]
        levels.append(unit)
        if return_lengths:
            mean = downsample(mean, size, filter=filter, edge=edge)
            lengths.append(np.clip(_length(mean), 0.0, 1.0).astype(np.float32))
    return (levels, lengths) if return_lengths else levels


def _halving(sizes) -> bool:
    steps = zip(sizes[:-1], sizes[1:], strict=True)
    return all(n == 2 * m or n == m == 1 for (h, w), (mh, mw) in steps
               for n, m in ((h, mh), (w, mw)))


def _is_packed(normals) -> bool:
    return (isinstance(normals, np.ndarray) and normals.ndim == 3 and 0 not in normals.shape
            and normals.dtype in (np.uint8, np.uint16) and normals.shape[2] in (3, 4))


def box_chain_on_device(top: np.ndarray, rt, source=None):
    """Enqueue levels 1, 2, ... of the box chain of a packed uint8 / uint16 (H, W, 3-4) map or
    of float32 unit normals (H, W, 3) whose sizes halve exactly (see
    :func:`mips_below_packed`), without waiting.

    ``source``: a buffer already holding ``top`` (C-contiguous), else one is made. Returns
    (levels, source): levels is a list of (level array, its buffer, event); keep ``source``
    (the top level's buffer) until the first event has completed. A packed map's
    first level comes straight from its texels (``mip_box_packed`` in kernels/texture/mips.cl:
    the same values as unpacking first, without the full-size float level), each next one from
    the level above on the device. Read a level with ``rt.read_into(array, buffer,
    wait_for=[event])``, or pass its buffer to a kernel."""
    import pyopencl as cl

    from ..cl.runtime import host_empty
    sizes = mip_sizes(*top.shape[:2])
    packed = _is_packed(top)
    if packed:
        src_type = "uchar" if top.dtype == np.uint8 else "ushort"
        first_kernel = rt.kernel("texture/mips", "mip_box_packed", (f"SRC_T={src_type}",))
    kernel = rt.kernel("texture/mips", "mip_box")
    src_array = np.ascontiguousarray(top)
    src = source if source is not None else rt.input_buffer(src_array)
    group = 8
    levels = []
    for (h, w), (mh, mw) in zip(sizes[:-1], sizes[1:], strict=True):
        out = host_empty((mh, mw, 3), np.float32)
        dst = rt.output_buffer(out, device_reads=True)
        above = levels[-1][1] if levels else src
        # each work-item makes MIP_LANES texels of a row
        items = -(-mw // MIP_LANES)
        size = (-(-items // group) * group, mh)
        if packed and not levels:
            scale = np.float32(2.0 / np.iinfo(top.dtype).max)
            first_kernel.set_args(src, dst, np.int32(w), np.int32(h), np.int32(top.shape[2]),
                                  scale, np.int32(mw), np.int32(mh))
            event = cl.enqueue_nd_range_kernel(rt.queue, first_kernel, size, (group, 1))
        else:
            kernel.set_args(above, dst, np.int32(w), np.int32(h), np.int32(mw), np.int32(mh))
            event = cl.enqueue_nd_range_kernel(rt.queue, kernel, size, (group, 1),
                                               wait_for=[levels[-1][2]] if levels else None)
        levels.append((out, dst, event))
    return levels, (src, src_array)


def mips_below_packed(packed: np.ndarray, *, edge: str = "wrap", filter: str = "box",
                      device=None) -> list[np.ndarray]:
    """Levels 1, 2, ... of :func:`normal_mips` of a packed uint8 / uint16 (H, W, 3-4) map:
    for the box chain of sizes that halve exactly, on the device (:func:`box_chain_on_device`),
    the first level straight from the packed texels."""
    if not _is_packed(packed):
        raise ValueError("mips_below_packed takes a packed uint8 / uint16 (H, W, 3-4) map")
    sizes = mip_sizes(*packed.shape[:2])
    if len(sizes) == 1:
        return []
    if not box_chain_fits(packed, filter=filter, device=device):
        unit = unit_normals_on_device(packed, None if device is False else device)
        return mips_of_unit(unit, edge=edge, filter=filter, device=device)[1:]
    from ..cl.runtime import get_runtime
    rt = get_runtime(device)
    levels, source = box_chain_on_device(packed, rt)  # source: alive until the reads are done
    for out, dst, event in levels:
        rt.read_into(out, dst, wait_for=[event])
    return [out for out, _, _ in levels]


def box_chain_fits(top: np.ndarray, *, filter: str, device) -> bool:
    """Whether :func:`box_chain_on_device` makes this map's chain (box filter, sizes that
    halve exactly, more than one level, an OpenCL device)."""
    sizes = mip_sizes(*top.shape[:2])
    return len(sizes) > 1 and filter == "box" and _halving(sizes) and device is not False


def _device_box_chain(unit: np.ndarray, device) -> list[np.ndarray]:
    """The box mip chain on an OpenCL device (:func:`box_chain_on_device`), read back."""
    from ..cl.runtime import get_runtime
    rt = get_runtime(device)
    top = np.ascontiguousarray(unit, np.float32)
    if len(mip_sizes(*top.shape[:2])) == 1:
        return [top]
    levels, source = box_chain_on_device(top, rt)  # source: alive until the reads are done
    for out, dst, event in levels:
        rt.read_into(out, dst, wait_for=[event])
    return [top] + [out for out, _, _ in levels]


def unit_normals_on_device(normals: np.ndarray, device=None) -> np.ndarray:
    """:func:`as_unit_normals` of a packed uint8 / uint16 map with 3 or 4 channels or of float
    (H, W, 3) normals, computed by kernels/texture/mips.cl (packed maps: the same values within
    float rounding; floats: the same bits on CPUs, twice numpy's speed at 2048^2); other
    inputs go to :func:`as_unit_normals`."""
    import pyopencl as cl

    from ..cl.runtime import get_runtime, host_empty
    if isinstance(normals, np.ndarray) and normals.ndim == 3 and 0 not in normals.shape \
            and normals.dtype.kind == "f" and device is not False:
        _check_float_shape(normals, "normals")  # finite: the kernel checks (below)
        rt = get_runtime(device)
        floats = np.ascontiguousarray(normals, np.float32)
        out = host_empty(floats.shape, np.float32)
        src, dst = rt.input_buffer(floats), rt.output_buffer(out)
        # the finite check is the kernel's (nonfinite), in the same pass over the texels
        flag = rt.reusable_buffer("normalise-nonfinite", 4)
        cleared = cl.enqueue_fill_buffer(rt.queue, flag, np.int32(0), 0, 4)
        kernel = rt.kernel("texture/mips", "normalise_normals")
        texels = floats.shape[0] * floats.shape[1]
        kernel.set_args(src, dst, np.int32(texels), flag)
        group = 64
        items = -(-texels // MIP_LANES)
        event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-items // group) * group,),
                                           (group,), wait_for=[cleared])
        rt.read_into(out, dst, wait_for=[event])
        nonfinite = np.zeros(1, np.int32)
        cl.enqueue_copy(rt.queue, nonfinite, flag, is_blocking=True)
        if nonfinite[0]:
            raise ValueError("normals contains NaN or infinite values")
        return out
    if not _is_packed(normals):
        return as_unit_normals(normals)
    rt = get_runtime(device)
    src_type = "uchar" if normals.dtype == np.uint8 else "ushort"
    kernel = rt.kernel("texture/mips", "unpack_normals", (f"SRC_T={src_type}",))
    packed = np.ascontiguousarray(normals)
    h, w, c = packed.shape
    out = np.empty((h, w, 3), np.float32)
    src, dst = rt.input_buffer(packed), rt.output_buffer(out)
    scale = np.float32(2.0 / np.iinfo(normals.dtype).max)
    kernel.set_args(src, dst, np.int32(h * w), np.int32(c), scale)
    group = 64
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-(h * w) // group) * group,),
                                       (group,))
    rt.read_into(out, dst, wait_for=[event])
    return out
