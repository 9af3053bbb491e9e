"""Normal-map conversions on the host: decoding any stored map, green flip, renormalising,
rebuilding z from two channels, and bit-depth changes.

Every function takes packed maps (uint8/uint16, or float in [0, 1] with
``float_encoding="packed"``) or unit float vectors (``float_encoding="unit"``, the default for
float arrays) and returns the same kind it was given, unless asked for another bit depth.
"""

from __future__ import annotations

import numpy as np

from ..validate import check_choice
from .pack import pack_normals

__all__ = ["FLOAT_ENCODINGS", "change_bits", "decode_normals", "encode_like", "flip_green",
           "rebuild_z", "renormalize"]

#: How a float normal map's values are read: unit vectors in [-1, 1], or packed (n + 1) / 2
#: in [0, 1] (what ``--bits 32`` writes).
FLOAT_ENCODINGS = ("unit", "packed")
_INT_MAX = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}
_BITS_DTYPE = {8: np.uint8, 16: np.uint16, 32: np.float32}


def check_normal_array(normals, name: str = "normals") -> np.ndarray:
    """Validate an (H, W, 2|3|4) uint8, uint16 or float normal map; return it."""
    if not isinstance(normals, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(normals).__name__}")
    if normals.ndim != 3 or normals.shape[2] not in (2, 3, 4):
        raise ValueError(f"{name} must be an (H, W, 3) or (H, W, 4) array, or (H, W, 2) for a "
                         f"two-channel map, not shape {normals.shape}")
    if normals.shape[0] == 0 or normals.shape[1] == 0:
        raise ValueError(f"{name} has no pixels (shape {normals.shape})")
    if normals.dtype not in _INT_MAX and normals.dtype.kind != "f":
        raise TypeError(f"{name} must be uint8, uint16 or float, not {normals.dtype}")
    if normals.dtype.kind == "f" and not np.isfinite(normals).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return normals


def is_quantised(normals: np.ndarray) -> bool:
    """True for integer (8- or 16-bit) maps."""
    return normals.dtype in _INT_MAX


def _encoding(normals: np.ndarray, float_encoding: str) -> str:
    check_choice("float_encoding", float_encoding, FLOAT_ENCODINGS)
    return "packed" if is_quantised(normals) else float_encoding


def decode_normals(normals, *, float_encoding: str = "unit", name: str = "normals",
                   rebuild: bool = True) -> np.ndarray:
    """Any stored map -> float32 (H, W, 3) vectors ``2p - 1`` (not renormalised).

    A fourth channel is ignored; a two-channel map gets ``z = sqrt(1 - clamp(x^2 + y^2, 0, 1))``.

    Examples
    --------
    >>> import numpy as np
    >>> decode_normals(np.array([[[128, 128, 255]]], np.uint8)).round(4)
    array([[[0.0039, 0.0039, 1.    ]]], dtype=float32)
    """
    normals = check_normal_array(normals, name)
    encoding = _encoding(normals, float_encoding)
    if is_quantised(normals):
        v = normals.astype(np.float32) * np.float32(2.0 / _INT_MAX[normals.dtype]) \
            - np.float32(1.0)
    elif encoding == "packed":
        v = normals.astype(np.float32) * np.float32(2.0) - np.float32(1.0)
    else:
        v = normals.astype(np.float32, copy=True)
    if v.shape[2] == 2:
        if not rebuild:
            return v
        z = np.sqrt(np.clip(1.0 - v[..., 0] ** 2 - v[..., 1] ** 2, 0.0, 1.0)).astype(np.float32)
        return np.concatenate([v, z[..., None]], axis=2)
    return np.ascontiguousarray(v[..., :3])


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.sqrt(np.sum(v.astype(np.float64) ** 2, axis=2, keepdims=True))
    out = (v / np.where(length == 0, 1.0, length)).astype(np.float32)
    out[length[..., 0] == 0] = (0.0, 0.0, 1.0)
    return out


def encode_like(unit: np.ndarray, like: np.ndarray, *, float_encoding: str = "unit",
                bits: int | None = None) -> np.ndarray:
    """Unit float32 normals -> the kind of ``like`` (same dtype and encoding), or ``bits``."""
    if bits is not None:
        return pack_normals(unit, bits=bits)
    if is_quantised(like):
        return pack_normals(unit, bits=8 if like.dtype == np.uint8 else 16)
    if _encoding(like, float_encoding) == "packed":
        return pack_normals(unit, bits=32).astype(like.dtype, copy=False)
    return unit.astype(like.dtype, copy=False)


def _check_bits(bits) -> None:
    if bits is not None and (isinstance(bits, bool) or bits not in _BITS_DTYPE):
        raise ValueError(f"bits must be 8, 16, 32 or None, not {bits!r}")


def flip_green(normals, *, float_encoding: str = "unit") -> np.ndarray:
    """OpenGL <-> DirectX: negate y. Exact on packed maps (``max - p``; 8-bit 128 <-> 127).

    Parameters
    ----------
    normals : ndarray
        (H, W, C) packed map (uint8, uint16, or float with ``float_encoding="packed"``) or unit
        float vectors; C is 2, 3 or 4 (other channels are kept).
    float_encoding : {"unit", "packed"}
        How float arrays are read.

    Returns
    -------
    ndarray
        Same shape and dtype.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.flip_green(np.array([[[128, 200, 255]]], np.uint8))
    array([[[128,  55, 255]]], dtype=uint8)
    """
    normals = check_normal_array(normals)
    out = normals.copy()
    if is_quantised(normals):
        out[..., 1] = normals.dtype.type(_INT_MAX[normals.dtype]) - normals[..., 1]
    elif _encoding(normals, float_encoding) == "packed":
        out[..., 1] = 1.0 - normals[..., 1]
    else:
        out[..., 1] = -normals[..., 1]
    return out


def renormalize(normals, *, float_encoding: str = "unit", bits: int | None = None) -> np.ndarray:
    """Scale every vector to unit length (a zero vector becomes (0, 0, 1)).

    Parameters
    ----------
    normals : ndarray
        (H, W, 2|3|4) map; see :func:`flip_green`. Two-channel maps get z rebuilt.
    float_encoding : {"unit", "packed"}
        How float arrays are read.
    bits : {8, 16, 32}, optional
        Pack the result at this depth (32: float (n + 1) / 2); default: the input's kind.

    Returns
    -------
    ndarray
        (H, W, 3) map of the input's kind (or ``bits``).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.renormalize(np.array([[[0.0, 0.0, 0.5]]], np.float32))
    array([[[0., 0., 1.]]], dtype=float32)
    """
    _check_bits(bits)
    unit = _unit(decode_normals(normals, float_encoding=float_encoding))
    return encode_like(unit, normals, float_encoding=float_encoding, bits=bits)


def rebuild_z(normals, *, float_encoding: str = "packed", bits: int | None = None) -> np.ndarray:
    """Two-channel (x, y) map -> three channels, ``z = sqrt(1 - clamp(x^2 + y^2, 0, 1))``.

    Parameters
    ----------
    normals : ndarray
        (H, W, 2) map (BC5-style), or (H, W, 3|4) whose first two channels are used (z is
        recomputed). Float inputs are read as packed [0, 1] values by default here, as
        two-channel textures store them.
    float_encoding : {"packed", "unit"}
        How float arrays are read.
    bits : {8, 16, 32}, optional
        Pack the result at this depth; default: the input's kind.

    Returns
    -------
    ndarray
        (H, W, 3) map of unit vectors (x, y kept where x^2 + y^2 <= 1).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.rebuild_z(np.array([[[128, 128]]], np.uint8))
    array([[[128, 128, 255]]], dtype=uint8)
    """
    _check_bits(bits)
    normals = check_normal_array(normals)
    v = decode_normals(normals[..., :2], float_encoding=float_encoding)
    unit = _unit(v)
    return encode_like(unit, normals, float_encoding=float_encoding, bits=bits)


def change_bits(normals, *, bits: int, float_encoding: str = "unit") -> np.ndarray:
    """Re-store a map at another bit depth (8, 16 or 32 = packed float), renormalised.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.change_bits(np.array([[[128, 128, 255]]], np.uint8), bits=16)[0, 0]
    array([32896, 32896, 65534], dtype=uint16)
    """
    _check_bits(bits)
    if bits is None:
        raise ValueError("bits must be 8, 16 or 32, not None")
    return renormalize(normals, float_encoding=float_encoding, bits=bits)
