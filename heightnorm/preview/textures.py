"""Images as the preview kernels read them: validation and the :class:`_Texture` description."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..validate import check_choice, check_finite
from .settings import FLOAT_ENCODINGS

_INTEGER_TYPES = {np.dtype(np.uint8): ("u8", 255.0), np.dtype(np.uint16): ("u16", 65535.0)}


@dataclass(frozen=True)
class _Texture:
    """A 2-D image as the preview kernels read it: a host array, or a device buffer."""

    type_name: str  #: "u8", "u16" or "f32"
    shape: tuple  #: (H, W)
    channels: int
    scale: float  #: value = raw * scale + bias
    bias: float = 0.0
    array: np.ndarray | None = None
    buffer: cl.Buffer | None = None


def _image_array(name: str, value, channels: tuple) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(value).__name__}")
    if value.ndim == 2 and 1 in channels:
        value = value[:, :, None]
    if value.ndim != 3 or value.shape[2] not in channels:
        wanted = ", ".join(f"(H, W, {c})" for c in channels)
        raise ValueError(f"{name} must have shape {wanted}, not {value.shape}")
    if value.shape[0] == 0 or value.shape[1] == 0:
        raise ValueError(f"{name} has no pixels (shape {value.shape})")
    if value.shape[0] * value.shape[1] >= 2**29:
        raise ValueError(f"{name} has {value.shape[0] * value.shape[1]} pixels; the preview "
                         f"takes at most 2**29 - 1")
    dtype = value.dtype.newbyteorder("=")
    if dtype not in _INTEGER_TYPES and dtype.kind != "f":
        raise TypeError(f"{name} must be uint8, uint16 or float, not {value.dtype}")
    if dtype.kind == "f":
        value = check_finite(name, np.ascontiguousarray(value, np.float32))
    else:
        value = np.ascontiguousarray(value, dtype)
    return value


def _normal_texture(normal_map, float_encoding: str) -> _Texture | None:
    check_choice("float_encoding", float_encoding, FLOAT_ENCODINGS)
    if normal_map is None:
        return None
    array = _image_array("normal_map", normal_map, (2, 3, 4))
    if array.dtype.kind == "f":
        if float_encoding == "unit":
            return _Texture("f32", array.shape[:2], array.shape[2], 1.0, 0.0, array)
        return _Texture("f32", array.shape[:2], array.shape[2], 2.0, -1.0, array)
    type_name, top = _INTEGER_TYPES[array.dtype]
    return _Texture(type_name, array.shape[:2], array.shape[2], 2.0 / top, -1.0, array)


def _albedo_texture(albedo) -> _Texture | None:
    if albedo is None:
        return None
    array = _image_array("albedo", albedo, (1, 2, 3, 4))
    if array.dtype.kind == "f":
        return _Texture("f32", array.shape[:2], array.shape[2], 1.0, 0.0, array)
    type_name, top = _INTEGER_TYPES[array.dtype]
    return _Texture(type_name, array.shape[:2], array.shape[2], 1.0 / top, 0.0, array)
