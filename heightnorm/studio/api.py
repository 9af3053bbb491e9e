"""What the studio's page asks for, without HTTP: load an image, render maps, save, download.

:class:`Studio` holds the one image being edited. Every computation goes through the library
(:func:`heightnorm.normal_map`, :func:`heightnorm.render_preview`), and Save / Download through
:func:`heightnorm.batch.files.convert_file`, the function ``heightnorm normal`` runs, with the
CLI's defaults for everything the page does not set: the files are byte for byte the CLI's.

While a slider moves the page asks for a *draft*: the map of a copy of the image box-averaged
to at most :data:`DRAFT_SIDE` pixels on its longest side, with the pixel-based settings
(strength, blur and flatten sigmas) scaled by the same factor so that it looks like the
full-size map; the detail bands are fixed pixel scales and are not scaled. Its lit preview is
:data:`LIT_SIZES` ``["draft"]`` pixels square, with the albedo at that size. The *full* result is
the map of the image itself, computed once the slider stops; the page is sent it (and its lit
preview is rendered from it) at most :data:`DISPLAY_SIDE` pixels on its longest side.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import struct
import tempfile
import threading
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..batch.files import DEFAULT_MAX_MEMORY, convert_file, default_output_path
from ..formats.images import PNG_COMPRESSION, image_extension_ok, read_image
from ..maps.detail import filter_height
from ..maps.height import height_from_image
from ..maps.normals import normal_map
from ..preview.render import DEFAULT_LIGHT, SHAPES, render_preview
from .options import command_line, library_options, parse_settings

__all__ = ["DISPLAY_SIDE", "DRAFT_DISPLAY_SIDE", "DRAFT_SIDE", "LIT_SIZES", "QUALITIES",
           "Studio", "StudioError", "downscale", "png_bytes", "safe_name"]

#: Longest side of the draft image computed while a slider moves.
DRAFT_SIDE = 512
#: Longest side of the normal map as the page shows it (Save / Download are full size).
DISPLAY_SIDE = 1024
#: ... and of a draft's map as sent to the page (the panel is 280 px wide; the draft map is
#: computed, and lights the preview, at up to DRAFT_SIDE): a quarter of the bytes to send,
#: base64-decode and decode as PNG in the browser for each update.
DRAFT_DISPLAY_SIDE = 256
#: quality -> side of the square lit preview (a draft is rendered small: rendering is the
#: largest part of an update, see docs/studio.md).
LIT_SIZES = {"draft": 256, "full": 512}
#: zlib level of the PNGs sent to the page: 0 (stored) for the normal map, whose noise hardly
#: compresses (level 1 took 0.34 s for 1024^2), 1 for the smooth lit preview of a full result.
PNG_LEVELS = {"draft": 0, "full": 1}
QUALITIES = tuple(LIT_SIZES)
ALBEDOS = ("input", "white")
#: What the input panel shows: the image, or the height the normals differentiate (after the
#: detail steps, :func:`heightnorm.filter_height`), stretched to the full grey range.
INPUT_VIEWS = ("image", "height")
DEFAULT_VIEW = {"shape": "sphere", "albedo": "input", "light": list(DEFAULT_LIGHT),
                "yaw": 0.0, "pitch": 0.0, "input": "image"}
#: Settings measured in pixels, scaled with the draft image.
_PIXEL_SETTINGS = ("strength", "blur", "flatten")


class StudioError(ValueError):
    """A request the studio refuses; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400, **extra):
        super().__init__(message)
        self.status = status
        self.extra = extra  # more fields for the page (e.g. ``exists`` and ``path``)


def safe_name(name: str) -> str:
    """A plain file name from an uploaded file's name: no folders, no leading dots, only
    letters, digits, ``._-`` and spaces (others become ``_``).

    Examples
    --------
    >>> from heightnorm.studio.api import safe_name
    >>> safe_name("../../etc/passwd"), safe_name("C:\\\\maps\\\\rock 1.png"), safe_name("..")
    ('passwd', 'rock 1.png', 'upload')
    """
    base = str(name).replace("\\", "/").rsplit("/", 1)[-1]
    base = "".join(c if c.isalnum() or c in "._- " else "_" for c in base).strip(" .")
    return base[:120] or "upload"


def downscale(image: np.ndarray, longest: int) -> tuple[np.ndarray, float]:
    """Box-average ``image`` (H, W, C) by the smallest integer factor that brings its longest
    side to at most ``longest``; returns the image (same dtype) and the scale (1 / factor).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.studio.api import downscale
    >>> small, scale = downscale(np.arange(16, dtype=np.uint8).reshape(4, 4, 1), 2)
    >>> small[..., 0].tolist(), scale
    ([[3, 5], [11, 13]], 0.5)
    """
    height, width = image.shape[:2]
    factor = math.ceil(max(height, width) / longest)
    if factor <= 1:
        return image, 1.0
    h, w = height // factor, width // factor
    blocks = image[:h * factor, :w * factor]
    count = factor * factor
    # sums of strided slices: rows, then columns (2-3x faster than reshape(...).sum(axis))
    if image.dtype.kind == "u":
        top = np.iinfo(image.dtype).max * count + count // 2
        wide = np.uint16 if top <= np.iinfo(np.uint16).max else \
            np.uint32 if top <= np.iinfo(np.uint32).max else np.uint64
    else:
        wide = np.float32
    rows = np.zeros((h, w * factor, image.shape[2]), wide)
    for i in range(factor):
        rows += blocks[i::factor]
    sums = np.zeros((h, w, image.shape[2]), wide)
    for j in range(factor):
        sums += rows[:, j::factor]
    if image.dtype.kind == "u":  # round half up: floor(mean + 1/2), in integers
        sums += count // 2
        mean = (sums // count).astype(image.dtype)
    else:
        mean = (sums / np.float32(count)).astype(image.dtype)
    return np.ascontiguousarray(mean), 1.0 / factor


def stretch_to_grey(height: np.ndarray) -> np.ndarray:
    """A float height (H, W[, 1]) as 8-bit grey, its minimum black and maximum white (mid-grey
    if it is flat).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.studio.api import stretch_to_grey
    >>> stretch_to_grey(np.array([[-1.0, 0.0, 3.0]], np.float32)).tolist()
    [[0, 64, 255]]
    """
    low, high = float(height.min()), float(height.max())
    if not high > low:
        return np.full(height.shape, 128, np.uint8)
    scale = np.float32(255.0 / (high - low))
    return ((height - np.float32(low)) * scale + np.float32(0.5)).astype(np.uint8)


def _to_display(image: np.ndarray) -> np.ndarray:
    """Any image (H, W, C) as 8-bit grey or RGB for the browser (alpha dropped)."""
    if image.shape[2] < 3:
        image = image[..., :1]
    else:
        image = image[..., :3]
    if image.dtype == np.uint8:
        return image
    if image.dtype == np.uint16:
        return ((image.astype(np.uint32) * 255 + 32767) // 65535).astype(np.uint8)
    values = np.nan_to_num(image.astype(np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    return (np.clip(values, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def png_bytes(image: np.ndarray, *, level: int = 1) -> bytes:
    """Encode an 8-bit (H, W), (H, W, 1) or (H, W, 3) array as PNG bytes (for the page).

    Rows use PNG's "up" filter and zlib ``level``; written here rather than through a file so
    that each preview costs one compression and no disk.

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.studio.api import png_bytes
    >>> png_bytes(np.zeros((2, 2, 3), np.uint8))[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
    """
    if image.ndim == 2:
        image = image[:, :, None]
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (1, 3):
        raise ValueError(f"png_bytes takes 8-bit grey or RGB, not {image.dtype} {image.shape}")
    height, width, channels = image.shape
    rows = image.reshape(height, width * channels)
    raw = np.empty((height, 1 + rows.shape[1]), np.uint8)
    raw[:, 0] = 2  # filter "up": each byte minus the byte above
    raw[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + \
            struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 0 if channels == 1 else 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), level)) + chunk(b"IEND", b""))


def parse_view(values: dict | None) -> dict:
    """Validate the lit preview's settings: shape, albedo ("input" or "white"), light, yaw,
    pitch."""
    values = {} if values is None else values
    if not isinstance(values, dict):
        raise StudioError("view must be an object")
    unknown = sorted(set(values) - set(DEFAULT_VIEW))
    if unknown:
        raise StudioError(f"unknown view settings {unknown}")
    view = dict(DEFAULT_VIEW, **values)
    if view["shape"] not in SHAPES:
        raise StudioError(f"shape must be one of {', '.join(SHAPES)}, not {view['shape']!r}")
    if view["input"] not in INPUT_VIEWS:
        raise StudioError(f"input must be one of {', '.join(INPUT_VIEWS)}, not "
                          f"{view['input']!r}")
    if view["albedo"] not in ALBEDOS:
        raise StudioError(f"albedo must be one of {', '.join(ALBEDOS)}, not {view['albedo']!r}")
    light = view["light"]
    if not isinstance(light, (list, tuple)) or len(light) != 3 or not all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
            for c in light) or not any(light):
        raise StudioError(f"light must be three finite numbers, not all zero, not {light!r}")
    for name in ("yaw", "pitch"):
        value = view[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or abs(value) > 360:
            raise StudioError(f"{name} must be a number of degrees in [-360, 360], "
                              f"not {value!r}")
    view["light"] = tuple(float(c) for c in light)
    return view


@dataclass
class _Image:
    """The image being edited: where it is read from, and how Save names it."""

    ident: int
    path: Path  # the file named on the command line, or the uploaded copy
    name: str  # how the command line shows it
    output_stem_path: Path  # default_output_path(this, ...) is where Save writes
    pixels: np.ndarray
    draft: np.ndarray
    draft_scale: float
    draft_albedo: np.ndarray  # the colour of a draft's lit preview, at its size
    shown_albedo: np.ndarray  # the colour of a full result's lit preview, <= DISPLAY_SIDE


class Studio:
    """The state behind one ``heightnorm studio`` page: one image and the last results.

    Parameters
    ----------
    out_dir : path, optional
        Where Save writes (``--out-dir``); default: the folder of the image named on the
        command line, or for an uploaded image the current folder.
    device : str, optional
        OpenCL device spec (``--device``).
    work_dir : path, optional
        Folder for uploaded copies and downloads (default: a new temporary folder, removed by
        :meth:`close`).

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.studio.api import Studio, png_bytes
    >>> studio = Studio()
    >>> info = studio.load_upload("../h.png", png_bytes(np.zeros((8, 16), np.uint8)))
    >>> info["name"], info["width"], info["height"]
    ('h.png', 16, 8)
    >>> studio.normal_map({"strength": 2})[0, 0].tolist()
    [128, 128, 255]
    >>> studio.close()
    """

    def __init__(self, *, out_dir=None, device=None, work_dir=None):
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.device = device
        self._own_work_dir = work_dir is None
        self.work_dir = Path(tempfile.mkdtemp(prefix="heightnorm-studio-") if work_dir is None
                             else work_dir)
        self.compute_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._image: _Image | None = None
        self._uploads = 0
        self._maps: dict[str, tuple] = {}
        self._shown: tuple | None = None

    # -- images -------------------------------------------------------------------------------

    def _message(self, exc: BaseException) -> str:
        """An error's text with the work folder left out (an upload is named as uploaded)."""
        text = str(exc)
        for folder in {str(self.work_dir), str(self.work_dir.resolve())}:
            text = re.sub(re.escape(folder) + r"/(upload|download)-[^/]+/", "", text)
        return text

    def _load(self, path: Path, name: str, stem_path: Path) -> dict:
        try:
            pixels = read_image(path)
            draft, scale = downscale(pixels, DRAFT_SIDE)
            albedo, _ = downscale(draft, LIT_SIZES["draft"])
            shown_albedo, _ = downscale(pixels, DISPLAY_SIDE)
            if pixels.dtype.kind == "f" and not np.isfinite(pixels).all():
                raise ValueError(f"{path}: contains NaN or infinite values")
        except (OSError, ValueError, TypeError) as exc:
            raise StudioError(self._message(exc)) from None
        with self._state_lock:
            ident = (self._image.ident + 1) if self._image else 1
            self._image = _Image(ident, path, name, stem_path, pixels, draft, scale, albedo,
                                 shown_albedo)
            self._maps.clear()
        return self.info()

    def load_file(self, path, *, name: str | None = None) -> dict:
        """Open an image named on the command line; Save writes beside it (or ``out_dir``)."""
        path = Path(path)
        return self._load(path, name or os.fspath(path), path)

    def load_upload(self, filename: str, data: bytes) -> dict:
        """Open an uploaded image (its bytes are kept in the work folder under a safe name);
        Save writes into ``out_dir`` or the current folder, named after ``filename``."""
        name = safe_name(filename)
        if not image_extension_ok(name):
            raise StudioError(f"{name}: not an image file name (use .png, .tif, .exr, .tga, "
                              f".jpg or .bmp)")
        with self._state_lock:
            self._uploads += 1
            folder = self.work_dir / f"upload-{self._uploads}"
        folder.mkdir(parents=True)
        path = folder / name
        path.write_bytes(data)
        return self._load(path, name, Path(name))

    def _current(self, ident=None) -> _Image:
        image = self._image
        if image is None:
            raise StudioError("no image yet: open or drop one", status=409)
        if ident is not None and ident != image.ident:
            raise StudioError("that image was replaced by another; reload the page", status=409)
        return image

    def save_folder(self) -> Path:
        """Where Save writes for the current image (or would, for an upload)."""
        if self.out_dir is not None:
            return self.out_dir
        image = self._image
        if image is not None and image.path == image.output_stem_path:
            return image.path.parent
        return Path.cwd()

    def info(self) -> dict | None:
        """The current image as the page shows it (None before one is opened)."""
        image = self._image
        if image is None:
            return None
        height, width, channels = image.pixels.shape
        return {"id": image.ident, "name": image.name, "width": width, "height": height,
                "channels": channels, "dtype": str(image.pixels.dtype),
                "draft_scale": image.draft_scale, "save_folder": str(self.save_folder())}

    def input_png(self, ident=None) -> bytes:
        """The input (its draft copy) as an 8-bit PNG for the page."""
        return png_bytes(_to_display(self._current(ident).draft))

    # -- results ------------------------------------------------------------------------------

    def command(self, settings: dict) -> str:
        """The ``heightnorm normal`` command line that writes what Save writes."""
        image = self._image
        name = image.name if image is not None else "INPUT"
        out_dir = None if self.out_dir is None else os.fspath(self.out_dir)
        return command_line(name, parse_settings(settings), out_dir=out_dir)

    def normal_map(self, settings: dict, *, quality: str = "full", ident=None) -> np.ndarray:
        """The 8-bit packed map the page shows: of the draft copy (settings in pixels scaled)
        or of the whole image; the last one per quality is kept for re-lighting."""
        if quality not in QUALITIES:
            raise StudioError(f"quality must be one of {', '.join(QUALITIES)}, not {quality!r}")
        settings = parse_settings(settings)
        image = self._current(ident)
        key = (image.ident, tuple(sorted((k, str(v)) for k, v in settings.items())))
        cached = self._maps.get(quality)
        if cached is not None and cached[0] == key:
            return cached[1]
        options = library_options(settings)
        options["bits"] = 8
        pixels = image.pixels
        if quality == "draft" and image.draft_scale != 1.0:
            pixels = image.draft
            for name in _PIXEL_SETTINGS:
                if options.get(name) is not None:
                    options[name] *= image.draft_scale
        try:
            packed = normal_map(pixels, device=self.device, **options)
        except (ValueError, TypeError, OSError) as exc:
            raise StudioError(f"{image.name}: {self._message(exc)}") from None
        self._maps[quality] = (key, packed)
        return packed

    def height(self, settings: dict, *, quality: str = "full", ident=None) -> np.ndarray:
        """The height the normals differentiate, float32 (H, W): :func:`height_from_image`
        then :func:`heightnorm.filter_height` with the detail settings (of the draft copy, with
        the sigmas scaled, for a draft). ``filter_height``'s dequantize works in 8-bit levels."""
        settings = parse_settings(settings)
        image = self._current(ident)
        options = library_options(settings)
        pixels = image.pixels
        if quality == "draft" and image.draft_scale != 1.0:
            pixels = image.draft
            for name in ("blur", "flatten"):
                if options.get(name) is not None:
                    options[name] *= image.draft_scale
        try:
            height = height_from_image(pixels, source=options["source"], srgb=options["srgb"],
                                       invert=options["invert"], device=self.device)
            return filter_height(height, blur=options["blur"], detail=options["detail"],
                                 flatten=options["flatten"], dequantize=options["dequantize"],
                                 edge=options["edge"], device=self.device)
        except (ValueError, TypeError, OSError) as exc:
            raise StudioError(f"{image.name}: {self._message(exc)}") from None

    def render(self, settings: dict, view: dict | None = None, *, quality: str = "draft",
               ident=None) -> dict:
        """The normal map and the lit preview as PNG bytes, with timings in milliseconds."""
        view = parse_view(view)
        t0 = time.perf_counter()
        packed = self.normal_map(settings, quality=quality, ident=ident)
        t1 = time.perf_counter()
        image = self._current(ident)
        # what the page shows of a full result: the map at most DISPLAY_SIDE pixels, lit with
        # the albedo at that size (a 512 px sphere cannot show more texels; sampling a larger
        # texture without mipmaps would only alias, and cost seconds at 4096^2)
        if quality == "draft":
            shown = packed
        elif self._shown is not None and self._shown[0] is packed:
            shown = self._shown[1]  # only the light or the view changed
        else:
            shown = downscale(packed, DISPLAY_SIDE)[0]
            self._shown = (packed, shown)
        albedo = None
        if view["albedo"] == "input":
            albedo = image.draft_albedo if quality == "draft" else image.shown_albedo
        side = LIT_SIZES[quality]
        lit = render_preview(shown, albedo=albedo, shape=view["shape"], size=(side, side),
                             light=view["light"], yaw=view["yaw"], pitch=view["pitch"],
                             convention=parse_settings(settings)["convention"],
                             float_encoding="packed",
                             albedo_srgb=albedo is None or albedo.dtype.kind == "u",
                             device=self.device)
        t2 = time.perf_counter()
        if quality == "draft":
            shown = downscale(packed, DRAFT_DISPLAY_SIDE)[0]
        result = {"normal_png": png_bytes(shown, level=0),
                  "lit_png": png_bytes(lit, level=PNG_LEVELS[quality])}
        if view["input"] == "height":
            height = self.height(settings, quality=quality, ident=ident)
            side = DRAFT_DISPLAY_SIDE if quality == "draft" else DISPLAY_SIDE
            result["height_png"] = png_bytes(stretch_to_grey(downscale(height[..., None],
                                                                       side)[0]), level=0)
        t3 = time.perf_counter()
        result["timings"] = {"map_ms": (t1 - t0) * 1e3, "lit_ms": (t2 - t1) * 1e3,
                             "png_ms": (t3 - t2) * 1e3, "size": list(packed.shape[1::-1])}
        return result

    # -- files --------------------------------------------------------------------------------

    def output_path(self, settings: dict) -> Path:
        """Where Save writes with these settings: ``<stem>_normal.png`` (``.exr`` for 32 bits)
        in :meth:`save_folder`, as ``heightnorm normal`` names it."""
        image = self._current()
        extension = ".exr" if parse_settings(settings)["bits"] == 32 else ".png"
        return default_output_path(image.output_stem_path, out_dir=self.save_folder(),
                                   extension=extension)

    def _convert(self, image: _Image, settings: dict, output: Path, overwrite: bool) -> None:
        options = library_options(parse_settings(settings))
        try:
            convert_file(image.path, output, alpha="none", overwrite=overwrite,
                         png_compression=PNG_COMPRESSION, max_memory=DEFAULT_MAX_MEMORY,
                         device=self.device, **options)
        except FileExistsError as exc:
            raise StudioError(self._message(exc), status=409) from None
        except (OSError, ValueError, TypeError) as exc:
            raise StudioError(self._message(exc)) from None

    def save(self, settings: dict, *, overwrite: bool = False, ident=None) -> Path:
        """Write the full-size map where :meth:`output_path` says, exactly as the CLI would;
        an existing file is replaced only with ``overwrite`` (StudioError 409 otherwise)."""
        image = self._current(ident)
        output = self.output_path(settings)
        if output.exists() and not overwrite:
            raise StudioError(f"{output}: already exists; confirm to replace it", status=409,
                              exists=True, path=str(output))
        self._convert(image, settings, output, overwrite)
        return output

    def download(self, settings: dict, *, ident=None) -> tuple[str, bytes]:
        """The bytes Save would write, and the file name, without writing into the folder."""
        image = self._current(ident)
        name = self.output_path(settings).name
        folder = Path(tempfile.mkdtemp(prefix="download-", dir=self.work_dir))
        try:
            self._convert(image, settings, folder / name, False)
            return name, (folder / name).read_bytes()
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def close(self) -> None:
        """Remove the work folder (uploaded copies) if this studio made it."""
        if self._own_work_dir:
            shutil.rmtree(self.work_dir, ignore_errors=True)
