"""Image files through OpenImageIO: reading with clear errors, atomic writing.

Every array is (H, W, C) in and out (OpenImageIO writes 2-D arrays transposed, so they are never
handed to it). Normal maps are data: they are written with ``oiio:ColorSpace=Raw`` and no sRGB
tag; alpha is kept unassociated (not premultiplied) on read and write.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

__all__ = ["READ_EXTENSIONS", "WRITE_BITS", "read_image", "write_image", "image_extension_ok"]

#: Extensions read_image is meant for (OpenImageIO reads more).
READ_EXTENSIONS = (".png", ".tif", ".tiff", ".exr", ".tga", ".jpg", ".jpeg", ".bmp")
#: Extension -> the bit depths write_image can store there (16 and 32 are half/float for EXR).
WRITE_BITS = {".png": (8, 16), ".tif": (8, 16, 32), ".tiff": (8, 16, 32), ".tga": (8,),
              ".exr": (16, 32), ".jpg": (8,), ".jpeg": (8,), ".bmp": (8,), ".gif": (8,)}
#: Default cap on the decoded size of one image (a file's header can claim anything).
MAX_READ_BYTES = 8 << 30
#: Default PNG zlib level: 1 writes several times faster than zlib's 6 for a few % more bytes.
PNG_COMPRESSION = 1
#: PNG row filter for zlib levels up to this one: libpng's single "up" filter (PNG_FILTER_UP)
#: instead of trying all five per row, which is 3-4x faster (a 2048^2 normal map: ~85 ms
#: instead of ~290 ms) for ~4% larger files. Higher levels keep libpng's adaptive choice.
PNG_FAST_FILTER_MAX_LEVEL = 3
_PNG_FILTER_UP = 0x20

_READ_TYPES = {oiio.UINT8: "uint8", oiio.UINT16: "uint16", oiio.HALF: "half", oiio.FLOAT: "float"}
_WRITE_TYPES = {8: "uint8", 16: "uint16", 32: "float"}
_UMASK = os.umask(0o022)  # read once: os.umask can only be read by setting it
os.umask(_UMASK)
_DTYPE_BITS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16, np.dtype(np.float16): 16,
               np.dtype(np.float32): 32, np.dtype(np.float64): 32}


def _unassociated_config() -> "oiio.ImageSpec":
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    return config


def _oiio_message(text: str) -> str:
    text = " ".join(str(text).split())
    return text or "unknown OpenImageIO error"


def image_extension_ok(path) -> bool:
    """True when ``path`` has an extension OpenImageIO can read."""
    ext = Path(path).suffix.lower().lstrip(".")
    if not ext:
        return False
    formats = oiio.get_string_attribute("extension_list")
    return any(ext in entry.split(":", 1)[1].split(",") for entry in formats.split(";")
               if ":" in entry)


def read_image(path, *, max_bytes: int = MAX_READ_BYTES) -> np.ndarray:
    """Read an image file into an (H, W, C) array.

    Parameters
    ----------
    path : str or os.PathLike
        A PNG, TIFF, EXR, TGA, JPEG or BMP file (or any other format OpenImageIO reads), 1 to 4
        channels (more are kept).
    max_bytes : int
        Refuse images whose decoded pixels would take more than this many bytes.

    Returns
    -------
    ndarray
        (H, W, C) uint8 or uint16 for 8- and 16-bit files, float16 for half, float32 for float;
        other integer types are read as float32 in [0, 1]. Alpha is not premultiplied.

    Raises
    ------
    FileNotFoundError, IsADirectoryError, OSError
        Missing file, a folder, or a file that is not a readable image (corrupt, truncated, too
        large); the message names the file.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "h.png")
    >>> heightnorm.write_image(path, np.zeros((4, 6, 1), np.uint8))
    >>> heightnorm.read_image(path).shape
    (4, 6, 1)
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise IsADirectoryError(f"{path}: is a folder, not an image file")
    if not os.access(path, os.R_OK):
        raise PermissionError(f"{path}: not readable (permission denied)")
    if os.path.getsize(path) == 0:
        raise OSError(f"{path}: empty file (0 bytes)")
    inp = oiio.ImageInput.open(path, _unassociated_config())
    if inp is None:
        raise OSError(f"{path}: not a readable image ({_oiio_message(oiio.geterror())})")
    try:
        spec = inp.spec()
        if spec.deep:
            raise OSError(f"{path}: deep images are not supported")
        if spec.depth > 1:
            raise OSError(f"{path}: volume images (depth {spec.depth}) are not supported")
        width, height, channels = spec.width, spec.height, spec.nchannels
        if width <= 0 or height <= 0 or channels <= 0:
            raise OSError(f"{path}: image has no pixels ({width}x{height}, {channels} channels)")
        fmt = _READ_TYPES.get(spec.format.basetype, "float")
        itemsize = {"uint8": 1, "uint16": 2, "half": 2, "float": 4}[fmt]
        nbytes = width * height * channels * itemsize
        if nbytes > max_bytes:
            raise OSError(f"{path}: {width}x{height} with {channels} channels needs "
                          f"{nbytes / 2**30:.1f} GiB, over the {max_bytes / 2**30:.1f} GiB limit")
        pixels = inp.read_image(0, 0, 0, channels, fmt)
        if pixels is None or not isinstance(pixels, np.ndarray):
            raise OSError(f"{path}: could not read the pixels, the file may be truncated or "
                          f"corrupt ({_oiio_message(inp.geterror())})")
    finally:
        inp.close()
    pixels = pixels.reshape(height, width, channels)
    return np.ascontiguousarray(pixels)


def _choose_bits(path: str, array: np.ndarray, bits) -> int:
    ext = Path(path).suffix.lower()
    if ext not in WRITE_BITS:
        raise ValueError(f"{path}: cannot write {ext or 'files without an extension'}; "
                         f"use one of {', '.join(sorted(WRITE_BITS))}")
    allowed = WRITE_BITS[ext]
    if bits is None:
        bits = _DTYPE_BITS.get(array.dtype)
        if bits is None:
            raise TypeError(f"{path}: cannot write an array of dtype {array.dtype}")
        if bits not in allowed:
            if array.dtype.kind == "f" and 16 in allowed:
                bits = 16
            elif array.dtype.kind == "f" and 32 not in allowed:
                raise ValueError(f"{path}: {ext} stores {'/'.join(map(str, allowed))}-bit "
                                 f"integers; pass bits= or write .exr or .tif for float data")
            else:
                bits = max(allowed)
    elif isinstance(bits, bool) or bits not in (8, 16, 32):
        raise ValueError(f"bits must be 8, 16, 32 or None, not {bits!r}")
    if bits not in allowed:
        raise ValueError(f"{path}: {ext} cannot store {bits}-bit data "
                         f"(it stores {', '.join(map(str, allowed))}-bit)")
    return bits


def write_image(path, array, *, bits: int | None = None, srgb: bool = False,
                overwrite: bool = False, png_compression: int = PNG_COMPRESSION) -> None:
    """Write an (H, W, C) array to an image file, atomically.

    The pixels go to a temporary file in the same folder, which is renamed over ``path`` only
    once complete, so an interrupted or failed write leaves nothing behind.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; the extension picks the format: .png (8/16-bit), .tif (8/16/32-bit),
        .tga (8-bit), .exr (16 = half, 32 = float), .jpg, .bmp, .gif (8-bit).
    array : ndarray
        (H, W, C) or (H, W) uint8, uint16 or float array with 1 to 4 channels. Float data is
        converted to the integer range as [0, 1] when written to an integer format.
    bits : {8, 16, 32}, optional
        Bit depth on disk; default from the dtype (uint8 8, uint16 16, float 32 or half for EXR).
    srgb : bool
        Tag the file as sRGB colour (for previews). Default False: tagged as raw data, as normal
        maps must be.
    overwrite : bool
        Replace an existing file; default False raises FileExistsError.
    png_compression : int
        zlib level 0-9 for PNG (default 1: fast). Levels up to 3 use libpng's "up" row filter
        only (several times faster than its adaptive choice of filter, a few % larger).

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "n.png")
    >>> heightnorm.write_image(path, np.full((2, 2, 3), 128, np.uint8))
    >>> os.path.exists(path)
    True
    """
    path = os.fspath(path)
    if not isinstance(array, np.ndarray):
        raise TypeError(f"array must be a numpy array, not {type(array).__name__}")
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or array.shape[0] == 0 or array.shape[1] == 0 \
            or not 1 <= array.shape[2] <= 4:
        raise ValueError(f"{path}: array must be (H, W) or (H, W, C) with 1 to 4 channels, not "
                         f"shape {array.shape}")
    bits = _choose_bits(path, array, bits)
    if not isinstance(png_compression, int) or not 0 <= png_compression <= 9:
        raise ValueError(f"png_compression must be an integer 0-9, not {png_compression!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{path}: output folder {folder} does not exist")
    if os.path.isdir(path):
        raise IsADirectoryError(f"{path}: is a folder")
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path}: already exists (pass overwrite=True / --overwrite)")
    ext = Path(path).suffix.lower()
    fmt = "half" if (ext == ".exr" and bits == 16) else _WRITE_TYPES[bits]
    if array.dtype == np.float64 or (array.dtype == np.float16 and fmt != "half"):
        array = array.astype(np.float32)
    array = np.ascontiguousarray(array)
    height, width, channels = array.shape
    spec = oiio.ImageSpec(width, height, channels, fmt)
    spec.attribute("oiio:ColorSpace", "sRGB" if srgb else "Raw")
    spec.attribute("oiio:UnassociatedAlpha", 1)
    if ext == ".png":
        spec.attribute("png:compressionLevel", png_compression)
        if png_compression <= PNG_FAST_FILTER_MAX_LEVEL:
            spec.attribute("png:filter", _PNG_FILTER_UP)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{Path(path).stem}.", suffix=f".tmp{ext}", dir=folder)
    except OSError as exc:
        raise PermissionError(f"{path}: cannot write in {folder} ({exc.strerror})") from None
    os.close(fd)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise OSError(f"{path}: no writer for {ext} ({_oiio_message(oiio.geterror())})")
        try:
            if not out.open(tmp, spec):
                raise OSError(f"{path}: cannot open for writing ({_oiio_message(out.geterror())})")
            if not out.write_image(array):
                raise OSError(f"{path}: write failed ({_oiio_message(out.geterror())})")
        finally:
            out.close()
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
