"""Read back the textures heightnorm writes: the base level of a DDS or KTX2 file, decoded."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..formats.texformats import TEXTURE_FORMATS
from .bc import decode_bc4, decode_bc5

__all__ = ["read_texture"]


def _decode(fmt, data: bytes, width: int, height: int) -> np.ndarray:
    if fmt.name in ("bc5", "bc5s"):
        image = decode_bc5(data, width, height, signed=fmt.signed)
    elif fmt.name in ("bc4", "bc4s"):
        image = decode_bc4(data, width, height, signed=fmt.signed)[..., None]
    else:
        dtype = np.dtype("<u2") if fmt.type_size == 2 else np.dtype(np.uint8)
        need = width * height * fmt.channels * dtype.itemsize
        if len(data) != need:
            raise ValueError(f"{len(data)} bytes in the base level, {need} expected")
        image = np.frombuffer(data, dtype).reshape(height, width, fmt.channels)
        image = image.astype(np.uint16 if fmt.type_size == 2 else np.uint8)
    if fmt.signed:  # SNORM: -127..127 (-128 reads as -127) -> [-1, 1]
        return np.maximum(image.astype(np.float32) / 127.0, -1.0)
    return np.ascontiguousarray(image)


def read_texture(path, *, max_bytes: int | None = None) -> np.ndarray | None:
    """The decoded base level of a DDS or KTX2 texture in a format heightnorm writes.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.dds`` or ``.ktx2`` file.
    max_bytes : int, optional
        Refuse textures whose decoded base level would take more than this many bytes.

    Returns
    -------
    ndarray or None
        (H, W, C): BC5 / RG8 / RG16 as 2 channels (x, y; uint8 or uint16), RGBA8 as 4, BC4 /
        R8 as 1; SNORM formats as float32 in [-1, 1]. None for a DDS file in a format
        heightnorm does not write (BC1, BC7, ...), which OpenImageIO may read instead.

    Raises
    ------
    OSError
        The file is not a valid DDS / KTX2 file, or is truncated; the message names it.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.texture.read import read_texture
    >>> path = os.path.join(tempfile.mkdtemp(), "n.ktx2")
    >>> heightnorm.write_texture(path, np.full((8, 8, 3), (128, 128, 255), np.uint8))
    >>> read_texture(path)[0, 0].tolist()
    [128, 128]
    """
    from ..formats.dds import read_dds
    from ..formats.ktx2 import read_ktx2
    name = os.fspath(path)
    data = Path(name).read_bytes()
    kind = Path(name).suffix.lower()
    errors: tuple = (ValueError, IndexError, KeyError, struct.error)
    try:
        import zstandard
        errors += (zstandard.ZstdError,)
    except ImportError:
        pass
    try:
        info = read_ktx2(data) if kind == ".ktx2" else read_dds(data)
    except ImportError:
        raise OSError(f"{name}: a Zstd-compressed KTX2 texture; reading it needs the zstandard "
                      "package (pip install zstandard)") from None
    except errors as exc:
        raise OSError(f"{name}: not a readable {kind[1:].upper()} texture ({exc})") from None
    if info["format"] is None:
        if kind == ".dds":
            return None
        raise OSError(f"{name}: KTX2 vkFormat {info['vk_format']} is not one heightnorm reads "
                      f"(it writes {', '.join(TEXTURE_FORMATS)})")
    fmt = TEXTURE_FORMATS[info["format"]]
    width, height = info["width"], info["height"]
    if max_bytes is not None and width * height * max(fmt.channels, 1) * 4 > max_bytes:
        raise OSError(f"{name}: {width}x{height} is over the {max_bytes / 2**30:.1f} GiB limit")
    if not info["levels"]:
        raise OSError(f"{name}: no texture levels")
    try:
        return _decode(fmt, info["levels"][0], width, height)
    except ValueError as exc:
        raise OSError(f"{name}: truncated or damaged base level ({exc})") from None
