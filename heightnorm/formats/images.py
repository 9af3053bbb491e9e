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

from ..validate import check_int, check_real
from .texformats import is_texture_path

__all__ = ["READ_EXTENSIONS", "WRITE_BITS", "ImageReader", "ImageWriter", "image_extension_ok",
           "read_image", "write_animation", "write_image"]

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
#: instead of trying all five per row, several times faster for ~4% larger files
#: (benchmarks/RESULTS.md, "PNG row filter"). Higher levels keep libpng's adaptive choice.
PNG_FAST_FILTER_MAX_LEVEL = 3
#: Frames per second an animation accepts (GIF stores delays in 1/100 s).
FPS_RANGE = (0.1, 100.0)
_PNG_FILTER_UP = 0x20
#: JPEG quality and chroma subsampling. A normal map's x and y live mostly in the chroma of
#: JPEG's YCbCr, so the usual 4:2:0 (chroma at half resolution, OpenImageIO's default) turns the
#: sample's map 8.2 degrees on average and 55 at worst; 4:4:4 at quality 98 gives 0.93 and 5.0
#: (99 gives 0.59 and 2.6 in a file larger than the PNG). docs/formats.md has the table.
JPEG_QUALITY = 98
JPEG_SUBSAMPLING = "4:4:4"

_READ_TYPES = {oiio.UINT8: "uint8", oiio.UINT16: "uint16", oiio.HALF: "half", oiio.FLOAT: "float"}
_WRITE_TYPES = {8: "uint8", 16: "uint16", 32: "float"}
_UMASK = os.umask(0o022)  # read once: os.umask can only be read by setting it
os.umask(_UMASK)
_DTYPE_BITS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16, np.dtype(np.float16): 16,
               np.dtype(np.float32): 32, np.dtype(np.float64): 32}


def check_fps(name: str, fps) -> float:
    """Frames per second of an animation: a number in ``FPS_RANGE``, for the library and CLI."""
    return check_real(name, fps, low=FPS_RANGE[0], high=FPS_RANGE[1])


def _unassociated_config() -> oiio.ImageSpec:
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


def _check_png_complete(path: str) -> None:
    """Refuse a PNG file without its closing IEND chunk (truncated) before libpng reads it and
    prints its own complaints to stderr."""
    with open(path, "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            return
        size = f.seek(0, os.SEEK_END)
        f.seek(max(8, size - 1024))
        if b"IEND" not in f.read():
            raise OSError(f"{path}: truncated PNG (the file ends before its IEND chunk)")


class ImageReader:
    """An open image file: its size and pixel type, and rows read on demand.

    Use as a context manager. ``read_rows`` reads scanlines ``[y0, y1)`` as (rows, W, C), so a
    huge file can be processed in bands; :func:`read_image` reads everything at once.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.formats.images import ImageReader
    >>> path = os.path.join(tempfile.mkdtemp(), "h.png")
    >>> heightnorm.write_image(path, np.arange(12, dtype=np.uint8).reshape(4, 3, 1))
    >>> with ImageReader(path) as r:
    ...     (r.height, r.width, r.channels), r.read_rows(1, 2)[0, :, 0].tolist()
    ((4, 3, 1), [3, 4, 5])
    """

    def __init__(self, path):
        path = os.fspath(path)
        self.path = path
        if not os.path.exists(path):
            raise FileNotFoundError(f"{path}: no such file")
        if os.path.isdir(path):
            raise IsADirectoryError(f"{path}: is a folder, not an image file")
        if not os.access(path, os.R_OK):
            raise PermissionError(f"{path}: not readable (permission denied)")
        if os.path.getsize(path) == 0:
            raise OSError(f"{path}: empty file (0 bytes)")
        _check_png_complete(path)
        inp = oiio.ImageInput.open(path, _unassociated_config())
        if inp is None:
            raise OSError(f"{path}: not a readable image ({_oiio_message(oiio.geterror())})")
        self._input = inp
        try:
            spec = inp.spec()
            if spec.deep:
                raise OSError(f"{path}: deep images are not supported")
            if spec.depth > 1:
                raise OSError(f"{path}: volume images (depth {spec.depth}) are not supported")
            self.width, self.height, self.channels = spec.width, spec.height, spec.nchannels
            self._y0 = spec.y
            if self.width <= 0 or self.height <= 0 or self.channels <= 0:
                raise OSError(f"{path}: image has no pixels ({self.width}x{self.height}, "
                              f"{self.channels} channels)")
            self._format = _READ_TYPES.get(spec.format.basetype, "float")
            self.dtype = np.dtype({"uint8": np.uint8, "uint16": np.uint16, "half": np.float16,
                                   "float": np.float32}[self._format])
        except BaseException:
            self.close()
            raise

    @property
    def nbytes(self) -> int:
        """Bytes of the decoded pixels."""
        return self.width * self.height * self.channels * self.dtype.itemsize

    def _failed(self, what: str) -> OSError:
        return OSError(f"{self.path}: could not read {what}, the file may be truncated or "
                       f"corrupt ({_oiio_message(self._input.geterror())})")

    def read_rows(self, y0: int, y1: int) -> np.ndarray:
        """Scanlines ``[y0, y1)`` as a (y1 - y0, W, C) array."""
        if not 0 <= y0 < y1 <= self.height:
            raise ValueError(f"{self.path}: rows [{y0}, {y1}) outside 0..{self.height}")
        pixels = self._input.read_scanlines(0, 0, self._y0 + y0, self._y0 + y1, 0, 0,
                                            self.channels, self._format)
        if pixels is None or not isinstance(pixels, np.ndarray):
            raise self._failed(f"rows {y0}-{y1 - 1}")
        return np.ascontiguousarray(pixels.reshape(y1 - y0, self.width, self.channels))

    def read_all(self) -> np.ndarray:
        """All pixels as an (H, W, C) array."""
        pixels = self._input.read_image(0, 0, 0, self.channels, self._format)
        if pixels is None or not isinstance(pixels, np.ndarray):
            raise self._failed("the pixels")
        return np.ascontiguousarray(pixels.reshape(self.height, self.width, self.channels))

    def close(self) -> None:
        if self._input is not None:
            self._input.close()
            self._input = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_image(path, *, max_bytes: int = MAX_READ_BYTES) -> np.ndarray:
    """Read an image file into an (H, W, C) array.

    Parameters
    ----------
    path : str or os.PathLike
        A PNG, TIFF, EXR, TGA, JPEG or BMP file (or any other format OpenImageIO reads), 1 to 4
        channels (more are kept), or a DDS / KTX2 texture (its base level; see
        :func:`heightnorm.texture.read.read_texture`).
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
    if is_texture_path(path) and os.path.isfile(path):
        # heightnorm's own textures (BC5, BC4, RG8, RG16, RGBA8, R8): decoded by its reader,
        # KTX2 always (OpenImageIO reads none); other DDS formats go to OpenImageIO
        from ..texture.read import read_texture
        image = read_texture(path, max_bytes=max_bytes)
        if image is not None:
            return image
    with ImageReader(path) as reader:
        if reader.nbytes > max_bytes:
            raise OSError(f"{reader.path}: {reader.width}x{reader.height} with "
                          f"{reader.channels} channels needs {reader.nbytes / 2**30:.1f} GiB, "
                          f"over the {max_bytes / 2**30:.1f} GiB limit")
        return reader.read_all()


def _choose_bits(path: str, dtype: np.dtype, bits) -> int:
    ext = Path(path).suffix.lower()
    if ext not in WRITE_BITS:
        raise ValueError(f"{path}: cannot write {ext or 'files without an extension'}; "
                         f"use one of {', '.join(sorted(WRITE_BITS))}")
    allowed = WRITE_BITS[ext]
    if bits is None:
        bits = _DTYPE_BITS.get(dtype)
        if bits is None:
            raise TypeError(f"{path}: cannot write an array of dtype {dtype}")
        if bits not in allowed:
            if dtype.kind == "f" and 16 in allowed:
                bits = 16
            elif dtype.kind == "f" and 32 not in allowed:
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


def _temporary_target(path: str, overwrite: bool) -> str:
    """Check that ``path`` may be written and make a temporary file beside it (same extension,
    so OpenImageIO picks the same format); :func:`_move_into_place` finishes the write."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{path}: output folder {folder} does not exist")
    if os.path.isdir(path):
        raise IsADirectoryError(f"{path}: is a folder")
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path}: already exists (pass overwrite=True / --overwrite)")
    ext = Path(path).suffix.lower()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{Path(path).stem}.", suffix=f".tmp{ext}", dir=folder)
    except OSError as exc:
        raise PermissionError(f"{path}: cannot write in {folder} ({exc.strerror})") from None
    os.close(fd)
    return tmp


def _move_into_place(tmp: str, path: str, overwrite: bool) -> None:
    os.chmod(tmp, 0o666 & ~_UMASK)
    if not overwrite and os.path.exists(path):
        raise FileExistsError(f"{path}: appeared while writing; not replaced")
    os.replace(tmp, path)


def _remove(tmp: str) -> None:
    if os.path.exists(tmp):
        os.unlink(tmp)


class ImageWriter:
    """An image file being written, atomically: rows go to a temporary file in the same folder,
    renamed over ``path`` by :meth:`commit` (or on leaving the ``with`` block without error).
    Anything else (an error, Ctrl-C) removes the temporary file and leaves ``path`` untouched.

    Parameters are those of :func:`write_image`, with the array's shape and dtype given as
    ``height, width, channels, dtype``. Rows must be written in order, top to bottom.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from heightnorm.formats.images import ImageWriter
    >>> path = os.path.join(tempfile.mkdtemp(), "n.png")
    >>> with ImageWriter(path, height=2, width=3, channels=3, dtype=np.uint8) as w:
    ...     w.write_rows(0, np.zeros((2, 3, 3), np.uint8))
    >>> os.path.exists(path)
    True
    """

    def __init__(self, path, *, height: int, width: int, channels: int, dtype,
                 bits: int | None = None, srgb: bool = False, overwrite: bool = False,
                 png_compression: int = PNG_COMPRESSION, metadata: dict | None = None):
        path = os.fspath(path)
        self.path = path
        dtype = np.dtype(dtype)
        if height <= 0 or width <= 0 or not 1 <= channels <= 4:
            raise ValueError(f"{path}: image must be at least 1x1 with 1 to 4 channels, not "
                             f"{width}x{height} with {channels}")
        self.bits = _choose_bits(path, dtype, bits)
        check_int("png_compression", png_compression, low=0, high=9)
        self._overwrite = overwrite
        self.height, self.width, self.channels = height, width, channels
        ext = Path(path).suffix.lower()
        fmt = "half" if (ext == ".exr" and self.bits == 16) else _WRITE_TYPES[self.bits]
        spec = oiio.ImageSpec(width, height, channels, fmt)
        spec.attribute("oiio:ColorSpace", "sRGB" if srgb else "Raw")
        spec.attribute("oiio:UnassociatedAlpha", 1)
        for key, value in (metadata or {}).items():  # see heightnorm.formats.metadata
            spec.attribute(key, value)
        if ext == ".png":
            spec.attribute("png:compressionLevel", png_compression)
            if png_compression <= PNG_FAST_FILTER_MAX_LEVEL:
                spec.attribute("png:filter", _PNG_FILTER_UP)
        elif ext in (".tif", ".tiff"):  # OpenImageIO's ZIP is ~4x slower than LZW at any level
            spec.attribute("compression", "lzw" if png_compression <= 3 else "zip")
        elif ext in (".jpg", ".jpeg"):
            spec.attribute("Compression", f"jpeg:{JPEG_QUALITY}")
            spec.attribute("jpeg:subsampling", JPEG_SUBSAMPLING)
        self._half = fmt == "half"
        self._next_row = 0
        self._output = None
        self._tmp = _temporary_target(path, overwrite)
        try:
            out = oiio.ImageOutput.create(self._tmp)
            if out is None:
                raise OSError(f"{path}: no writer for {ext} ({_oiio_message(oiio.geterror())})")
            if not out.open(self._tmp, spec):
                raise OSError(f"{path}: cannot open for writing ({_oiio_message(out.geterror())})")
            self._output = out
        except BaseException:
            self.abort()
            raise

    def write_rows(self, y0: int, rows: np.ndarray) -> None:
        """Write (n, W, C) ``rows`` as scanlines ``[y0, y0 + n)``; ``y0`` must follow the last."""
        if rows.ndim == 2:
            rows = rows[:, :, None]
        if y0 != self._next_row or rows.shape[1:] != (self.width, self.channels) \
                or y0 + rows.shape[0] > self.height:
            raise ValueError(f"{self.path}: rows of shape {rows.shape} at {y0} do not continue "
                             f"the {self.width}x{self.height}x{self.channels} image at "
                             f"{self._next_row}")
        if rows.dtype == np.float64 or (rows.dtype == np.float16 and not self._half):
            rows = rows.astype(np.float32)
        rows = np.ascontiguousarray(rows)
        if not self._output.write_scanlines(y0, y0 + rows.shape[0], 0, rows):
            raise OSError(f"{self.path}: write failed ({_oiio_message(self._output.geterror())})")
        self._next_row += rows.shape[0]

    def commit(self) -> None:
        """Finish the file and rename it into place."""
        if self._next_row != self.height:
            raise ValueError(f"{self.path}: only {self._next_row} of {self.height} rows written")
        out, self._output = self._output, None
        try:
            if not out.close():
                raise OSError(f"{self.path}: write failed ({_oiio_message(out.geterror())})")
            _move_into_place(self._tmp, self.path, self._overwrite)
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop the temporary file; ``path`` is left as it was."""
        if self._output is not None:
            self._output.close()
            self._output = None
        _remove(self._tmp)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
        else:
            self.abort()


def write_image(path, array, *, bits: int | None = None, srgb: bool = False,
                overwrite: bool = False, png_compression: int = PNG_COMPRESSION,
                metadata: dict | None = None) -> None:
    """Write an (H, W, C) array to an image file, atomically.

    The pixels go to a temporary file in the same folder, which is renamed over ``path`` only
    once complete, so an interrupted or failed write leaves nothing behind.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; the extension picks the format: .png (8/16-bit), .tif (8/16/32-bit),
        .tga (8-bit), .exr (16 = half, 32 = float), .jpg, .bmp, .gif (8-bit). JPEG is lossy:
        it is written at quality 98 with full-resolution chroma (4:4:4), which keeps a normal
        map within about 1 degree on average (5 at worst) of the PNG.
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
        only (several times faster than its adaptive choice of filter, a few % larger). For
        TIFF, levels up to 3 pick LZW (fast) and higher ones ZIP (smaller, ~4x slower).
    metadata : dict, optional
        String attributes for the file (see :mod:`heightnorm.formats.metadata`).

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
    height, width, channels = array.shape
    with ImageWriter(path, height=height, width=width, channels=channels, dtype=array.dtype,
                     bits=bits, srgb=srgb, overwrite=overwrite,
                     png_compression=png_compression, metadata=metadata) as writer:
        writer.write_rows(0, array)


def write_animation(path, frames, *, fps: float = 12.0, loop: int = 0,
                    overwrite: bool = False) -> None:
    """Write 8-bit RGB frames as an animated GIF, atomically (sRGB colour, like previews).

    Each frame is a subimage of the file, with ``FramesPerSecond`` and the loop count
    (``oiio:LoopCount``) set; OpenImageIO's GIF writer builds a palette per frame.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.gif`` file.
    frames : sequence of ndarray
        One or more uint8 (H, W, 3) frames of the same size.
    fps : float
        Frames per second, 0.1 to 100 (GIF stores delays in 1/100 s, so it is rounded).
    loop : int
        Times to play, 0 (default) for forever.
    overwrite : bool
        Replace an existing file; default False raises FileExistsError.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.formats.images import write_animation
    >>> path = os.path.join(tempfile.mkdtemp(), "a.gif")
    >>> write_animation(path, [np.full((4, 4, 3), k * 60, np.uint8) for k in range(3)])
    >>> os.path.exists(path)
    True
    """
    path = os.fspath(path)
    if Path(path).suffix.lower() != ".gif":
        raise ValueError(f"{path}: animations are written as .gif files")
    frames = list(frames)
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    first = frames[0]
    for k, frame in enumerate(frames):
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.ndim != 3 \
                or frame.shape[2] != 3 or frame.shape != first.shape or 0 in frame.shape:
            raise ValueError(f"{path}: frame {k} must be a uint8 (H, W, 3) array like frame 0 "
                             f"{getattr(first, 'shape', None)}, not "
                             f"{getattr(frame, 'dtype', type(frame).__name__)} "
                             f"{getattr(frame, 'shape', '')}")
    fps = check_fps("fps", fps)
    loop = check_int("loop", loop, low=0, high=65535)
    height, width = first.shape[:2]
    spec = oiio.ImageSpec(width, height, 3, "uint8")
    spec.attribute("oiio:ColorSpace", "sRGB")
    spec.attribute("FramesPerSecond", oiio.TypeDesc("rational"), (int(round(fps * 1000)), 1000))
    spec.attribute("oiio:LoopCount", loop)
    spec.attribute("gif:LoopCount", loop)  # the older name, for older readers
    tmp = _temporary_target(path, overwrite)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise OSError(f"{path}: no GIF writer ({_oiio_message(oiio.geterror())})")
        try:
            if not out.open(tmp, [spec] * len(frames)):
                raise OSError(f"{path}: cannot open for writing ({_oiio_message(out.geterror())})")
            for k, frame in enumerate(frames):
                if k and not out.open(tmp, spec, "AppendSubimage"):
                    raise OSError(f"{path}: cannot add frame {k} "
                                  f"({_oiio_message(out.geterror())})")
                if not out.write_image(np.ascontiguousarray(frame)):
                    raise OSError(f"{path}: write failed ({_oiio_message(out.geterror())})")
        finally:
            out.close()
        _move_into_place(tmp, path, overwrite)
    except BaseException:
        _remove(tmp)
        raise
