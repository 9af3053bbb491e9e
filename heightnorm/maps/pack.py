"""Packing unit normals to [0, 1] storage and back, on the host.

The kernels pack the same way from the normal before it is rounded to float32 (hn_inv_length
and PACK_UNORM_SCALED in kernels/common.h), so their maps equal ``pack_normals`` of the float
normals except, by one level, where a value lies within float32 rounding of a tie.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pack_normals", "unpack_normals"]

_HALF_MAX = {8: (np.uint8, 127.5), 16: (np.uint16, 32767.5)}


def _check_normals_array(normals, name: str) -> np.ndarray:
    if not isinstance(normals, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(normals).__name__}")
    if normals.ndim != 3 or normals.shape[2] not in (2, 3, 4):
        raise ValueError(f"{name} must be an (H, W, 3) array (or (H, W, 2) for two-channel "
                         f"maps), not shape {normals.shape}")
    return normals


def pack_normals(normals, *, bits: int = 8) -> np.ndarray:
    """Pack unit normals for storage: ``p = (n + 1) / 2``, rounded to nearest for integers.

    Parameters
    ----------
    normals : ndarray
        (H, W, 3) float unit normals, components in [-1, 1].
    bits : {8, 16, 32}
        8 or 16: round-to-nearest of ``p * (2**bits - 1)`` as uint8/uint16; 32: float32 ``p``.

    Returns
    -------
    ndarray
        (H, W, 3) uint8, uint16 or float32. The flat normal (0, 0, 1) packs to exactly
        (128, 128, 255) at 8 bits and (32768, 32768, 65535) at 16 bits.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.pack_normals(np.array([[[0.0, 0.0, 1.0]]]))
    array([[[128, 128, 255]]], dtype=uint8)
    """
    normals = _check_normals_array(normals, "normals")
    if normals.dtype.kind != "f":
        raise TypeError(f"normals must be a float array, not {normals.dtype}")
    n = np.clip(normals.astype(np.float32, copy=False), -1.0, 1.0)
    if bits == 32 and not isinstance(bits, bool):
        return (n + np.float32(1.0)) * np.float32(0.5)
    if isinstance(bits, bool) or bits not in _HALF_MAX:
        raise ValueError(f"bits must be 8, 16 or 32, not {bits!r}")
    dtype, half_max = _HALF_MAX[bits]
    # Round to nearest in float32: n * max / 2 + (max / 2 + 0.5), whose constant (128 or 32768)
    # is exact; the value is >= 0.5 and the cast truncates.
    return (n * np.float32(half_max) + np.float32(half_max + 0.5)).astype(dtype)


def unpack_normals(packed) -> np.ndarray:
    """Unpack a stored normal map to unit normals: ``normalize(2p - 1)``.

    Parameters
    ----------
    packed : ndarray
        (H, W, 3) or (H, W, 4) uint8, uint16 or float ([0, 1]) normal map (a fourth channel is
        ignored), or (H, W, 2) two-channel map whose z is rebuilt as ``sqrt(1 - x^2 - y^2)``.

    Returns
    -------
    ndarray
        float32 (H, W, 3) unit normals; a zero vector unpacks to (0, 0, 1).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.unpack_normals(np.array([[[128, 128, 255]]], np.uint8)).round(3)
    array([[[0.004, 0.004, 1.   ]]], dtype=float32)
    """
    packed = _check_normals_array(packed, "packed")
    if packed.dtype == np.uint8:
        p = packed.astype(np.float32) / np.float32(255.0)
    elif packed.dtype == np.uint16:
        p = packed.astype(np.float32) / np.float32(65535.0)
    elif packed.dtype.kind == "f":
        p = packed.astype(np.float32)
    else:
        raise TypeError(f"packed must be uint8, uint16 or float, not {packed.dtype}")
    n = p * np.float32(2.0) - np.float32(1.0)
    if n.shape[2] == 2:
        z = np.sqrt(np.clip(1.0 - n[..., 0] ** 2 - n[..., 1] ** 2, 0.0, 1.0))
        n = np.concatenate([n, z[..., None]], axis=2)
    n = n[..., :3]
    length = np.sqrt(np.sum(n.astype(np.float64) ** 2, axis=2, keepdims=True))
    flat = length[..., 0] == 0
    out = (n / np.where(length == 0, 1.0, length)).astype(np.float32)
    out[flat] = (0.0, 0.0, 1.0)
    return out
