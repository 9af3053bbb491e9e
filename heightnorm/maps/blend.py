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

from ..cl.runtime import get_runtime, host_empty
from ..options import check_choice
from .convert import check_normal_array, decode_normals, encode_like

__all__ = ["BLEND_METHODS", "blend_normals"]

BLEND_METHODS = ("rnm", "whiteout", "udn", "pd", "linear")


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
    b = np.ascontiguousarray(decode_normals(base, float_encoding=float_encoding, name="base"))
    d = np.ascontiguousarray(decode_normals(detail, float_encoding=float_encoding,
                                            name="detail"))
    count = b.shape[0] * b.shape[1]
    if count >= 2**31:
        raise ValueError("base has more than 2**31 - 1 pixels")
    rt = get_runtime(device)
    out = host_empty(b.shape, np.float32)
    kernel = rt.kernel("maps/blend", "blend_normals", (f"HN_BLEND_{method}",))
    src_b, src_d, dst = rt.input_buffer(b), rt.input_buffer(d), rt.output_buffer(out)
    kernel.set_args(src_b, src_d, dst, np.int32(count), np.float32(detail_strength))
    import pyopencl as cl
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (count,), None)
    rt.read_into(out, dst, wait_for=[event])
    return encode_like(out, base, float_encoding=float_encoding)
