"""BC4 and BC5 block compression (OpenCL encoder, numpy decoder).

BC5 stores a normal map's x in red and y in green, two BC4 blocks per 4x4 texels (16 bytes);
engines rebuild z = sqrt(1 - x^2 - y^2). BC4 stores one channel (roughness, AO) in 8 bytes.
The encoder (kernels/texture/bc.cl) searches endpoints in both interpolation modes, beyond plain
min/max, and encodes float unit normals directly when given them (no 8-bit rounding first).
"""

from __future__ import annotations

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime
from ..validate import check_choice

__all__ = ["BC_QUALITIES", "DEFAULT_BC_QUALITY", "decode_bc4", "decode_bc5", "encode_bc4",
           "encode_bc5", "exhaustive_bc"]

#: Value ranges of the formats' endpoints: UNORM 0..255, SNORM -127..127 (-128 reads as -127).
_RANGES = {False: (0, 255), True: (-127, 127)}
#: Encoder effort: starts (min/max, then also inset by half a step), least-squares refits per
#: start (BC_FLOOR_CEIL=1: each tries the four integer pairs around the unrounded solution),
#: rounds of the neighbour climb, and its largest step. BC_COMPASS=0: every round tries the
#: eight neighbours at distances 1, 2, 4, ... BC_MAX_STEP; BC_COMPASS=1: a compass search, each
#: block its own step (BC_MAX_STEP at first, halved when no neighbour is better, down to 1),
#: eight neighbours per round.
BC_QUALITIES = {
    "fast": dict(BC_STARTS=1, BC_REFITS=1, BC_ROUNDS=1, BC_MAX_STEP=1, BC_COMPASS=0,
                 BC_FLOOR_CEIL=0),
    "normal": dict(BC_STARTS=1, BC_REFITS=1, BC_ROUNDS=5, BC_MAX_STEP=4, BC_COMPASS=1,
                   BC_FLOOR_CEIL=0),
    "high": dict(BC_STARTS=2, BC_REFITS=3, BC_ROUNDS=4, BC_MAX_STEP=8, BC_COMPASS=0,
                 BC_FLOOR_CEIL=0),
}
#: The default "normal" search of 0c33fdb, for the benchmark's A/B in one run.
_PREVIOUS_NORMAL = dict(BC_STARTS=2, BC_REFITS=2, BC_ROUNDS=2, BC_MAX_STEP=4, BC_COMPASS=0,
                        BC_FLOOR_CEIL=0)
DEFAULT_BC_QUALITY = "normal"
#: Work-group size along x, fixed so that PoCL compiles one work-group function for every image
#: (and mip level) size; work-items past the last block store nothing.
_GROUP = 8
#: Blocks one work-item encodes at once, one per float8 lane (BC_LANES in kernels/texture/bc.cl).
_LANES = 8
_SRC_TYPES = {np.dtype(np.uint8): "uchar", np.dtype(np.uint16): "ushort",
              np.dtype(np.float32): "float"}


def _check_signed(signed) -> bool:
    if not isinstance(signed, bool):
        raise TypeError(f"signed must be True (SNORM) or False (UNORM), not {signed!r}")
    return signed


def _unit_scale(signed: bool) -> tuple[float, float]:
    """scale, offset from unit-normal components in [-1, 1] onto the endpoints' range."""
    return (127.0, 0.0) if signed else (127.5, 127.5)


def _source(array, channels: int, name: str, signed: bool, float_kind: str,
            check_finite: bool = True):
    """The contiguous source array, its channel count, and scale / offset onto the range.
    ``check_finite=False`` for float levels the library made itself (finite by construction;
    the check costs a third of encoding a level)."""
    if not isinstance(array, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(array).__name__}")
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or array.shape[2] < channels or 0 in array.shape:
        want = "(H, W) or (H, W, 1+)" if channels == 1 else "(H, W, >= 2)"
        raise ValueError(f"{name} must be a {want} array, not shape {array.shape}")
    if array.dtype.kind == "u" and array.dtype.itemsize <= 2:
        full = float(np.iinfo(array.dtype).max)
        scale, offset = (254.0 / full, -127.0) if signed else (255.0 / full, 0.0)
    elif array.dtype.kind == "f":
        # the whole array first (contiguous: 5x faster), the channels used only if that fails
        if check_finite and not (np.isfinite(array).all()
                                 or np.isfinite(array[..., :channels]).all()):
            raise ValueError(f"{name} contains NaN or infinite values")
        if float_kind == "unit":  # components in [-1, 1]
            scale, offset = _unit_scale(signed)
        else:  # values in [0, 1] (or [-1, 1] for SNORM)
            scale, offset = (127.0, 0.0) if signed else (255.0, 0.0)
        array = array.astype(np.float32, copy=False)
    else:
        raise TypeError(f"{name} must be uint8, uint16 or float, not {array.dtype}")
    return np.ascontiguousarray(array), scale, offset


def _prepare(array, nchan: int, signed: bool, scale: float, offset: float):
    """The array the encoder reads, with its scale / offset: widened 8-bit uint16 maps
    (v * 257) become the 8-bit map they hold (the same texels, and the integer search)."""
    if array.dtype == np.uint16 and not signed:
        wide = array[..., :nchan]
        # the first row rules out most true 16-bit maps at once
        if not (wide[:1] % 257).any() and not (wide % 257).any():
            return np.ascontiguousarray(wide // 257, np.uint8), 1.0, 0.0
    return array, scale, offset


def _kernel(rt, dtype, nchan: int, signed: bool, scale: float, offset: float,
            kernel_name: str = "bc_encode", quality: str = DEFAULT_BC_QUALITY,
            search: dict | None = None):
    lo, hi = _RANGES[signed]
    # the search measures its candidates in 16-bit integer lanes (kernels/texture/bc.cl,
    # BC_FIX): 8-bit UNORM texels are integers on the endpoints' scale, others quarter levels
    integer_texels = dtype == np.uint8 and not signed and scale == 1.0 and offset == 0.0
    fix = (search or {}).get("BC_FIX", 1 if integer_texels else 4)
    defines = (f"SRC_T={_SRC_TYPES[np.dtype(dtype)]}", f"NCHAN={nchan}", f"VMIN={lo}",
               f"VMAX={hi}", f"BC_LANES={_LANES}", f"BC_FIX={fix}",
               *(f"{k}={v}" for k, v in (search or BC_QUALITIES[quality]).items()
                 if k != "BC_FIX"))
    return rt.kernel("texture/bc", kernel_name, defines)


def _image_args(width: int, height: int, channels: int, scale: float, offset: float) -> tuple:
    """The arguments bc_encode and bc_exhaustive share after their buffers (first channel 0)."""
    return (np.int32(width), np.int32(height), np.int32(channels), np.int32(0),
            np.float32(scale), np.float32(offset), np.int32(-(-width // 4)),
            np.int32(-(-height // 4)))


def _enqueue_encode(rt, src, height: int, width: int, channels: int, dtype, nchan: int,
                    signed: bool, scale: float, offset: float, quality: str = DEFAULT_BC_QUALITY,
                    search: dict | None = None, wait_for=None):
    """Enqueue bc_encode of the (height, width, channels) image in buffer ``src``; returns
    (blocks array, its buffer, event): read the array with ``rt.read_into`` after the event."""
    kernel = _kernel(rt, dtype, nchan, signed, scale, offset, quality=quality, search=search)
    blocks_x, blocks_y = -(-width // 4), -(-height // 4)
    out = np.empty(blocks_x * blocks_y * nchan, np.uint64)
    dst = rt.output_buffer(out)
    kernel.set_args(src, dst, *_image_args(width, height, channels, scale, offset))
    items = -(-blocks_x // _LANES)
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-items // _GROUP) * _GROUP,
                                                          blocks_y), (_GROUP, 1),
                                       wait_for=wait_for)
    return out, dst, event


def _encode(array, nchan: int, signed: bool, scale: float, offset: float, device,
            kernel_name: str = "bc_encode", quality: str = DEFAULT_BC_QUALITY,
            search: dict | None = None):
    rt = get_runtime(device)
    array, scale, offset = _prepare(array, nchan, signed, scale, offset)
    height, width, channels = array.shape
    src = rt.input_buffer(array)
    if kernel_name == "bc_encode":
        out, dst, event = _enqueue_encode(rt, src, height, width, channels, array.dtype, nchan,
                                          signed, scale, offset, quality, search)
        rt.read_into(out, dst, wait_for=[event])
        return out.tobytes(), None
    kernel = _kernel(rt, array.dtype, nchan, signed, scale, offset, kernel_name, quality,
                     search)
    blocks_x, blocks_y = -(-width // 4), -(-height // 4)
    out = np.empty(blocks_x * blocks_y * nchan, np.uint64)
    dst = rt.output_buffer(out)
    err = np.empty(out.shape, np.float32)
    err_buf = rt.output_buffer(err)
    kernel.set_args(src, dst, err_buf, *_image_args(width, height, channels, scale, offset))
    gx = -(-blocks_x // _GROUP) * _GROUP
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (gx, blocks_y, nchan), (_GROUP, 1, 1))
    rt.read_into(out, dst, wait_for=[event])
    rt.read_into(err, err_buf, wait_for=[event])
    return out.tobytes(), err


def encode_bc5(normals, *, signed: bool = False, quality: str = DEFAULT_BC_QUALITY,
               device=None) -> bytes:
    """Compress a normal map's x and y to BC5 blocks (one mip level).

    Parameters
    ----------
    normals : ndarray
        Packed uint8 / uint16 (H, W, >= 2) (channels 0 and 1 are used), or float (H, W, >= 2)
        unit-normal components in [-1, 1] (encoded without rounding to 8 bits first).
    signed : bool
        False (default): BC5_UNORM, x and y stored as (n + 1) / 2. True: BC5_SNORM, n * 127.
    quality : {"fast", "normal", "high"}
        Encoder effort (see :data:`BC_QUALITIES`); on fBm normal maps "normal" (default) comes
        within about 2% of the best possible RMSE, "high" within about 1.5%, "fast" within
        about 6% at about twice the speed of "normal".
    device : optional
        OpenCL device (see :func:`heightnorm.list_devices`).

    Returns
    -------
    bytes
        ceil(H/4) * ceil(W/4) blocks of 16 bytes in row-major order (red block, then green);
        sizes not a multiple of 4 are padded by repeating the edge texels.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> flat = np.full((4, 4, 3), (128, 128, 255), np.uint8)
    >>> data = heightnorm.encode_bc5(flat)
    >>> len(data), heightnorm.decode_bc5(data, 4, 4)[0, 0].tolist()
    (16, [128, 128])
    """
    signed = _check_signed(signed)
    array, scale, offset = _source(normals, 2, "normals", signed, "unit")
    check_choice("quality", quality, tuple(BC_QUALITIES))
    return _encode(array, 2, signed, scale, offset, device, quality=quality)[0]


def encode_bc4(values, *, signed: bool = False, quality: str = DEFAULT_BC_QUALITY,
               device=None) -> bytes:
    """Compress one channel (roughness, AO, height) to BC4 blocks (one mip level).

    Parameters
    ----------
    values : ndarray
        uint8 / uint16 (H, W) or (H, W, C) (channel 0 is used), or float in [0, 1]
        ([-1, 1] with ``signed``).
    signed : bool
        BC4_SNORM instead of BC4_UNORM.
    quality : {"fast", "normal", "high"}
        Encoder effort, as for :func:`encode_bc5`.
    device : optional
        OpenCL device.

    Returns
    -------
    bytes
        ceil(H/4) * ceil(W/4) blocks of 8 bytes, row-major, edge texels repeated as padding.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> ramp = np.arange(16, dtype=np.uint8).reshape(4, 4) * 16
    >>> bool((heightnorm.decode_bc4(heightnorm.encode_bc4(ramp), 4, 4) == ramp).all())
    False
    >>> two = np.where(np.eye(4) > 0, 200, 10).astype(np.uint8)
    >>> bool((heightnorm.decode_bc4(heightnorm.encode_bc4(two), 4, 4) == two).all())
    True
    """
    signed = _check_signed(signed)
    array, scale, offset = _source(values, 1, "values", signed, "value")
    check_choice("quality", quality, tuple(BC_QUALITIES))
    return _encode(array, 1, signed, scale, offset, device, quality=quality)[0]


def exhaustive_bc(values, *, channels: int = 2, signed: bool = False, device=None):
    """The best possible BC4 (channels=1) / BC5 (2) blocks: every endpoint pair, both modes.

    The reference the encoder is measured against (slow: 65,536 pairs per block; use crops).
    Takes the same inputs as :func:`encode_bc5` / :func:`encode_bc4`; returns (bytes, squared
    error per block and channel, float32, in levels^2).
    """
    signed = _check_signed(signed)
    kind = "unit" if channels == 2 else "value"
    array, scale, offset = _source(values, channels, "values", signed, kind)
    return _encode(array, channels, signed, scale, offset, device, "bc_exhaustive")


def _check_data(data, width, height, block_bytes: int, name: str) -> np.ndarray:
    for label, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{label} must be a positive integer, not {value!r}")
    blocks_x, blocks_y = -(-int(width) // 4), -(-int(height) // 4)
    raw = np.frombuffer(bytes(data), np.uint8)
    need = blocks_x * blocks_y * block_bytes
    if raw.size != need:
        raise ValueError(f"{name}: {raw.size} bytes, but {width}x{height} needs {need} "
                         f"({blocks_x}x{blocks_y} blocks of {block_bytes} bytes)")
    return raw.reshape(blocks_y, blocks_x, block_bytes)


def _decode_channel(blocks: np.ndarray, width: int, height: int, signed: bool) -> np.ndarray:
    """(by, bx, 8) BC4 blocks -> (height, width) values (uint8, or int8 when signed)."""
    by, bx = blocks.shape[:2]
    if signed:
        e = blocks[..., :2].view(np.int8).astype(np.int32)
        e = np.maximum(e, -127)
    else:
        e = blocks[..., :2].astype(np.int32)
    e0, e1 = e[..., 0], e[..., 1]
    lo, hi = _RANGES[signed]
    k = np.arange(1, 7)
    eight = (e0 > e1)[..., None]
    e0k, e1k = e0[..., None], e1[..., None]
    p8 = np.floor(((7 - k) * e0k + k * e1k) / 7.0 + 0.5)
    k5 = np.arange(1, 5)
    p6 = np.floor(((5 - k5) * e0k + k5 * e1k) / 5.0 + 0.5)
    p6 = np.concatenate([p6, np.full(e0.shape + (1,), lo), np.full(e0.shape + (1,), hi)], -1)
    palette = np.concatenate([e0k, e1k, np.where(eight, p8, p6)], -1).astype(np.int32)
    bits = np.zeros(blocks.shape[:2], np.uint64)
    for b in range(6):
        bits |= blocks[..., 2 + b].astype(np.uint64) << np.uint64(8 * b)
    shifts = (np.arange(16, dtype=np.uint64) * np.uint64(3))
    index = ((bits[..., None] >> shifts) & np.uint64(7)).astype(np.intp)
    texels = np.take_along_axis(palette, index, axis=-1)  # (by, bx, 16)
    image = texels.reshape(by, bx, 4, 4).transpose(0, 2, 1, 3).reshape(by * 4, bx * 4)
    return image[:height, :width].astype(np.int8 if signed else np.uint8)


def decode_bc4(data, width: int, height: int, *, signed: bool = False) -> np.ndarray:
    """Decode BC4 blocks (as :func:`encode_bc4` writes them) to an (H, W) uint8 image.

    Interpolated values are rounded to nearest (decoders and GPUs differ by up to one level).
    With ``signed``, BC4_SNORM to int8 in [-127, 127].

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.decode_bc4(bytes([7, 7, 0, 0, 0, 0, 0, 0]), 2, 2).tolist()
    [[7, 7], [7, 7]]
    """
    signed = _check_signed(signed)
    blocks = _check_data(data, width, height, 8, "BC4 data")
    return _decode_channel(blocks, int(width), int(height), signed)


def decode_bc5(data, width: int, height: int, *, signed: bool = False) -> np.ndarray:
    """Decode BC5 blocks to an (H, W, 2) uint8 image (x in channel 0, y in 1).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> block = bytes([128, 128, 0, 0, 0, 0, 0, 0, 255, 255, 0, 0, 0, 0, 0, 0])
    >>> heightnorm.decode_bc5(block, 1, 1).tolist()
    [[[128, 255]]]
    """
    signed = _check_signed(signed)
    blocks = _check_data(data, width, height, 16, "BC5 data")
    return np.stack([_decode_channel(blocks[..., :8], int(width), int(height), signed),
                     _decode_channel(blocks[..., 8:], int(width), int(height), signed)], axis=-1)
