"""Layering a detail normal map over a base map on the device (kernels/maps/blend.cl).

Methods (Barre-Brisebois and Hill, "Blending in Detail", 2012), with base ``b`` and detail
``d`` unit vectors:

- ``rnm`` (Reoriented Normal Mapping; Unreal's ``BlendAngleCorrectedNormals``): the detail
  rotated by the rotation that takes (0, 0, 1) to the base normal.
  ``t = b + (0, 0, 1)``, ``u = d * (-1, -1, 1)``, ``r = t dot(t, u) / t.z - u``.
- ``whiteout`` (Unity's ``BlendNormals``): ``normalize(b.xy + d.xy, b.z d.z)``.
- ``udn``: ``normalize(b.xy + d.xy, b.z)`` (cheap; flattens strong details).
- ``pd`` (partial derivatives): ``normalize(b.xy d.z + d.xy b.z, b.z d.z)``; the slopes add,
  so it equals the normals of the summed heights.
- ``linear``: ``normalize(b + d)``, the naive average (halves both; a flat detail does *not*
  return the base).
"""

from __future__ import annotations

import math

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime, host_empty
from ..validate import check_choice
from .convert import FLOAT_ENCODINGS, check_normal_array, encode_like

__all__ = ["BLEND_METHODS", "blend_normals"]

BLEND_METHODS = ("rnm", "whiteout", "udn", "pd", "linear")
_SOURCE_TYPES = {np.dtype(np.uint8): "uchar", np.dtype(np.uint16): "ushort",
                 np.dtype(np.float32): "float"}


def _device_array(normals: np.ndarray) -> np.ndarray:
    if normals.dtype.kind == "f" and normals.dtype != np.float32:
        normals = normals.astype(np.float32)
    return np.ascontiguousarray(normals)


def _decoding(normals: np.ndarray, float_encoding: str) -> tuple:
    """(scale, offset) of v * scale + offset for the kernel."""
    if normals.dtype.kind == "u":
        return np.float32(2.0 / np.iinfo(normals.dtype).max), np.float32(-1.0)
    if float_encoding == "packed":
        return np.float32(2.0), np.float32(-1.0)
    return np.float32(1.0), np.float32(0.0)


def blend_normals(base, detail, *, method: str = "rnm", detail_strength: float = 1.0,
                  float_encoding: str = "unit", device=None) -> np.ndarray:
    """Blend a detail normal map over a base normal map.

    Parameters
    ----------
    base, detail : ndarray
        Maps of the same height and width: (H, W, 2|3|4) uint8/uint16 packed, or float unit
        vectors (packed [0, 1] floats with ``float_encoding="packed"``). A fourth channel is
        ignored; two-channel maps get z rebuilt.
    method : {"rnm", "whiteout", "udn", "pd", "linear"}
        Blend formula (see the module notes). Default "rnm".
    detail_strength : float
        Gain on the detail's slopes before blending: 0 leaves the base, 1 the detail as stored,
        2 doubles its slopes.
    float_encoding : {"unit", "packed"}
        How float arrays are read (both inputs).
    device : pyopencl.Device or str, optional
        OpenCL device (see :func:`heightnorm.cl.runtime.resolve_device`).

    Returns
    -------
    ndarray
        (H, W, 3) unit normals of the base's kind: packed at its bit depth for integer maps,
        float otherwise (packed floats for ``float_encoding="packed"``).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> base = np.full((2, 2, 3), (0.6, 0.0, 0.8), np.float32)
    >>> flat = np.full((2, 2, 3), (0.0, 0.0, 1.0), np.float32)
    >>> heightnorm.blend_normals(base, flat)[0, 0].round(6)
    array([0.6, 0. , 0.8], dtype=float32)
    """
    check_choice("method", method, BLEND_METHODS)
    if isinstance(detail_strength, bool) or not isinstance(detail_strength,
                                                           (int, float, np.number)) \
            or not math.isfinite(detail_strength) or abs(detail_strength) > 1e6:
        raise ValueError(f"detail_strength must be a finite number with |value| <= 1e6, not "
                         f"{detail_strength!r}")
    base = check_normal_array(base, "base")
    detail = check_normal_array(detail, "detail")
    if base.shape[:2] != detail.shape[:2]:
        raise ValueError(f"base and detail must have the same height and width, not "
                         f"{base.shape[1]}x{base.shape[0]} and "
                         f"{detail.shape[1]}x{detail.shape[0]}")
    check_choice("float_encoding", float_encoding, FLOAT_ENCODINGS)
    b, d = _device_array(base), _device_array(detail)
    count = b.shape[0] * b.shape[1]
    if count >= 2**31:
        raise ValueError("base has more than 2**31 - 1 pixels")
    rt = get_runtime(device)
    out = host_empty(b.shape[:2] + (3,), np.float32)
    kernel = rt.kernel("maps/blend", "blend_normals",
                       (f"HN_BLEND_{method}", f"HN_BASE_T={_SOURCE_TYPES[b.dtype]}",
                        f"HN_DETAIL_T={_SOURCE_TYPES[d.dtype]}"))
    src_b, src_d, dst = rt.input_buffer(b), rt.input_buffer(d), rt.output_buffer(out)
    kernel.set_args(src_b, src_d, dst, np.int32(count),
                    np.int32(b.shape[2]), *_decoding(b, float_encoding),
                    np.int32(d.shape[2]), *_decoding(d, float_encoding),
                    np.float32(detail_strength))
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (count,), None)
    rt.read_into(out, dst, wait_for=[event])
    return encode_like(out, base, float_encoding=float_encoding)
