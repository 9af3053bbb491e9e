"""File-level conversion: one image file -> one normal-map file, whole or in bands.

Used by the CLI (``heightnorm normal``) and usable from Python; :mod:`.pool` runs many at once,
:mod:`.paths` decides names and what may be written, :mod:`.bands` cuts large images. Every
output is written atomically (see :class:`heightnorm.formats.images.ImageWriter`); inputs are
never overwritten.
"""

from __future__ import annotations

import dataclasses
import os
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..formats.images import PNG_COMPRESSION, ImageReader, ImageWriter
from ..formats.metadata import settings_metadata
from ..maps.height import height_from_image, height_weights, prepare_image
from ..maps.normals import packed_from_image
from ..maps.pipeline import check_bits
from ..settings import ALPHA_MODES, MapSettings
from ..validate import check_int
from .bands import band_rows
from .paths import check_output_path

__all__ = ["ALPHA_MODES", "DEFAULT_MAX_MEMORY", "Cancelled", "convert_file"]

#: Working-set budget above which a file is processed in horizontal bands.
DEFAULT_MAX_MEMORY = 2 << 30


class Cancelled(Exception):
    """A conversion stopped because its ``cancel`` event was set (nothing was written)."""


def _to_depth(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Unit-range float values as ``dtype`` (rounded for integers, clipped to [0, 1])."""
    values = np.clip(values.astype(np.float32, copy=False), 0.0, 1.0)
    if np.dtype(dtype).kind == "u":
        scale = np.iinfo(dtype).max
        return (values * np.float32(scale) + np.float32(0.5)).astype(dtype)
    return values.astype(dtype)


@dataclass(frozen=True)
class _Job:
    """One conversion's settings and device (shared by whole-image and banded paths)."""

    settings: MapSettings
    device: object

    def bytes_per_pixel(self, channels: int, itemsize: int) -> int:
        """Host working set per pixel: input (and its prepared copy), height, output, alpha."""
        out_bytes = check_bits(self.settings.output.bits)[1]().itemsize
        return 2 * min(channels, 4) * itemsize + 4 + 2 * 4 * out_bytes

    def output_channels(self, input_channels: int) -> int:
        alpha = self.settings.output.alpha
        keeps = alpha == "keep" and min(input_channels, 4) in (2, 4)
        return 4 if keeps or alpha == "height" else 3

    def convert(self, pixels: np.ndarray, name: str) -> np.ndarray:
        """(H, W, C) image pixels -> the packed map to store, (H, W, 3 or 4)."""
        try:
            data = prepare_image(pixels, name=name, check_finite=False)  # normal_map checks
            packed = packed_from_image(data.array, self.settings, device=self.device)
        except (TypeError, ValueError) as exc:
            message = str(exc)
            raise ValueError(message if message.startswith(name) else f"{name}: {message}") \
                from None
        alpha = self.settings.output.alpha
        if alpha == "keep" and data.channels in (2, 4):
            a = data.array[..., data.channels - 1].astype(np.float32) * np.float32(data.scale)
            packed = np.concatenate([packed, _to_depth(a, packed.dtype)[..., None]], axis=2)
        elif alpha == "height":
            h = height_from_image(data.array, device=self.device,
                                  **dataclasses.asdict(self.settings.height))
            packed = np.concatenate([packed, _to_depth(h, packed.dtype)[..., None]], axis=2)
        return packed


def convert_file(input_path, output_path, *, settings: MapSettings | None = None,
                 overwrite: bool = False, png_compression: int = PNG_COMPRESSION,
                 max_memory: int = DEFAULT_MAX_MEMORY, tile_rows: int | None = None,
                 cancel: threading.Event | None = None, device=None,
                 texture: dict | None = None, **options) -> str:
    """Read an image file, make its normal map and write it (atomically).

    Formats with text metadata record the settings and the version (never paths or times,
    :mod:`heightnorm.formats.metadata`), so the same settings give the same bytes, whoever
    calls (the ``normal`` command, the studio's Save).

    Images whose working set would exceed ``max_memory`` bytes (or any image when ``tile_rows``
    is given) are processed in horizontal bands with a halo as wide as the filter needs, read
    and written scanline by scanline; the result is identical, pixel for pixel, to the
    whole-image result for every filter and edge mode.

    Parameters
    ----------
    input_path, output_path : str or os.PathLike
        Input image and output file (the extension picks the format, see
        :func:`heightnorm.write_image`). The output must not be the input.
    bits : {8, 16, 32}, in ``options``
        Bit depth of the stored map (32: float, for .exr or .tif).
    alpha : {"none", "keep", "height"}, in ``options``
        "none": RGB; "keep": carry the input's alpha over (RGB when it has none); "height":
        store the extracted height in alpha (before the detail options).
    overwrite : bool
        Replace an existing output (never the input).
    png_compression : int
        zlib level 0-9 for PNG output.
    max_memory : int
        Host memory budget in bytes for one image; larger images are processed in bands.
    tile_rows : int, optional
        Process in bands of this many rows regardless of size.
    cancel : threading.Event, optional
        When set (by another thread), stop before writing and raise :class:`Cancelled`.
    settings : MapSettings, optional
        Every option of the map at once (:class:`heightnorm.settings.MapSettings`); give either
        it or keyword ``options``.
    device : pyopencl.Device or str, optional
        OpenCL device, see :func:`heightnorm.normal_map`.
    **options
        The keyword options of :meth:`heightnorm.settings.MapSettings.from_options`:
        ``bits``, ``alpha`` and those of :func:`heightnorm.normal_map` (``source``,
        ``strength``, ``filter``, ``edge``, ``blur``, ...).
    texture : dict, optional
        Options of :func:`heightnorm.texture.write.write_texture_set` for .dds / .ktx2 outputs.

    Returns
    -------
    str
        "whole" or "bands": how the file was processed.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.batch.files import convert_file
    >>> folder = tempfile.mkdtemp()
    >>> heightnorm.write_image(os.path.join(folder, "h.png"), np.zeros((8, 8), np.uint8))
    >>> convert_file(os.path.join(folder, "h.png"), os.path.join(folder, "n.png"))
    'whole'
    >>> heightnorm.read_image(os.path.join(folder, "n.png"))[0, 0]
    array([128, 128, 255], dtype=uint8)
    """
    if settings is None:
        settings = MapSettings.from_options(**options)
    elif options:
        raise TypeError(f"convert_file() takes settings or keyword options, not both "
                        f"({', '.join(sorted(options))})")
    if tile_rows is not None:
        check_int("tile_rows", tile_rows, low=1)
    check_int("max_memory", max_memory, low=1)
    job = _Job(settings, device)
    bits = settings.output.bits
    check_output_path(input_path, output_path, overwrite=overwrite)
    if Path(output_path).suffix.lower() in (".dds", ".ktx2"):  # GPU textures: whole image
        from ..texture.write import convert_file_to_texture
        return convert_file_to_texture(input_path, output_path, job, overwrite=overwrite,
                                       **(texture or {}))
    name = os.fspath(input_path)

    def stop_requested():
        if cancel is not None and cancel.is_set():
            raise Cancelled(f"{name}: cancelled")

    with ImageReader(input_path) as reader:
        try:
            height_weights(min(reader.channels, 4), settings.height.source)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        height, width = reader.height, reader.width
        per_row = width * job.bytes_per_pixel(reader.channels, reader.dtype.itemsize)
        whole = tile_rows is None and per_row * height <= max_memory
        writer_args = dict(height=height, width=width,
                           channels=job.output_channels(reader.channels),
                           dtype=check_bits(bits)[1], bits=bits, overwrite=overwrite,
                           png_compression=png_compression,
                           metadata=settings_metadata("normal", settings.options()))
        if whole:
            packed = job.convert(reader.read_all(), name)
            stop_requested()
            with ImageWriter(output_path, **writer_args) as writer:
                writer.write_rows(0, packed)
            return "whole"
        halo = settings.halo
        band = tile_rows or max(1, max_memory // per_row - 2 * halo)
        cache: dict[int, np.ndarray] = {}
        with ImageWriter(output_path, **writer_args) as writer:
            for y0 in range(0, height, band):
                stop_requested()
                y1 = min(height, y0 + band)
                rows, above = band_rows(reader, y0, y1, halo, settings.normals.edge, cache)
                packed = job.convert(rows, name)
                writer.write_rows(y0, packed[above:above + (y1 - y0)])
        return "bands"




# The pool and the path policy, importable from here as before.
from .paths import default_output_path, expand_inputs  # noqa: E402
from .pool import BatchResult, convert_batch  # noqa: E402

__all__ += ["BatchResult", "check_output_path", "convert_batch", "default_output_path",
            "expand_inputs"]
