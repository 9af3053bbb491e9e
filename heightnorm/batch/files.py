"""File-level conversion: image files -> normal-map files, whole or in bands, one or a batch.

Used by the CLI (``heightnorm normal``) and usable from Python. Every output is written atomically
(see :class:`heightnorm.formats.images.ImageWriter`); inputs are never overwritten.
"""

from __future__ import annotations

import glob
import os
import threading
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..maps.height import height_from_image, height_weights, prepare_image
from ..validate import check_choice, check_int
from ..formats.images import PNG_COMPRESSION, ImageReader, ImageWriter, image_extension_ok
from ..maps.detail import DetailSettings
from ..maps.normals import DEFAULT_STRENGTH, NormalSettings, check_bits, normal_map

DETAIL_OPTIONS = ("blur", "detail", "flatten", "dequantize")

__all__ = ["ALPHA_MODES", "DEFAULT_MAX_MEMORY", "BatchResult", "Cancelled", "convert_batch",
           "convert_file", "default_output_path", "expand_inputs"]

#: ``alpha`` choices: RGB only, the input's alpha carried over, or the height stored in alpha.
ALPHA_MODES = ("none", "keep", "height")
#: Working-set budget above which a file is processed in horizontal bands.
DEFAULT_MAX_MEMORY = 2 << 30


class Cancelled(Exception):
    """A conversion stopped because its ``cancel`` event was set (nothing was written)."""


def default_output_path(input_path, *, out_dir=None, suffix: str = "_normal",
                        extension: str = ".png") -> Path:
    """``<out_dir or input folder>/<input stem><suffix><extension>``.

    Examples
    --------
    >>> from heightnorm.batch.files import default_output_path
    >>> str(default_output_path("tex/rock.jpg"))
    'tex/rock_normal.png'
    >>> str(default_output_path("tex/rock.jpg", out_dir="normals", extension=".exr"))
    'normals/rock_normal.exr'
    """
    input_path = Path(input_path)
    folder = Path(out_dir) if out_dir is not None else input_path.parent
    return folder / f"{input_path.stem}{suffix}{extension}"


def expand_inputs(items, *, suffix: str = "_normal") -> tuple[list[Path], list[str]]:
    """Expand files, folders (their image files) and glob patterns into a list of files.

    Files named explicitly are kept as given (even if missing, so that their error names them).
    From folders and globs, only image files are taken, and files whose stem already ends with
    ``suffix`` (earlier outputs) are left out.

    Returns
    -------
    (files, problems)
        The files in order without duplicates, and one message per item that matched nothing.

    Examples
    --------
    >>> from heightnorm.batch.files import expand_inputs
    >>> expand_inputs(["no/such/*.png"])
    ([], ['no/such/*.png: no files match'])
    """
    files: list[Path] = []
    problems: list[str] = []
    seen: set[str] = set()

    def add(path: Path) -> None:
        key = os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            files.append(path)

    def wanted(path: Path) -> bool:
        return path.is_file() and image_extension_ok(path) and not path.stem.endswith(suffix)

    for item in map(str, items):
        if os.path.isdir(item):
            found = sorted(p for p in Path(item).iterdir() if wanted(p))
            if not found:
                problems.append(f"{item}: folder has no image files")
            for p in found:
                add(p)
        elif glob.has_magic(item) and not os.path.exists(item):
            found = sorted(Path(p) for p in glob.glob(item) if wanted(Path(p)))
            if not found:
                problems.append(f"{item}: no files match")
            for p in found:
                add(p)
        else:
            add(Path(item))
    return files, problems


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(input_path, output_path, *, overwrite: bool) -> None:
    """Refuse an output that is the input, or that exists while ``overwrite`` is False."""
    input_path, output_path = Path(input_path), Path(output_path)
    if _same_file(input_path, output_path) or input_path.resolve() == output_path.resolve():
        raise ValueError(f"{output_path}: output is the input file; refusing to overwrite it")
    if output_path.is_dir():
        raise IsADirectoryError(f"{output_path}: output is a folder")
    if output_path.exists() and not overwrite:
        raise FileExistsError(f"{output_path}: already exists (use --overwrite to replace it)")
    if not output_path.parent.resolve().is_dir():
        raise FileNotFoundError(f"{output_path}: output folder {output_path.parent} does not exist")


def _to_depth(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Unit-range float values as ``dtype`` (rounded for integers, clipped to [0, 1])."""
    values = np.clip(values.astype(np.float32, copy=False), 0.0, 1.0)
    if np.dtype(dtype).kind == "u":
        scale = np.iinfo(dtype).max
        return (values * np.float32(scale) + np.float32(0.5)).astype(dtype)
    return values.astype(dtype)


@dataclass(frozen=True)
class _Job:
    """Validated options of one conversion (shared by whole-image and banded paths)."""

    bits: int
    alpha: str
    height_options: dict
    normal_options: dict
    device: object

    @property
    def halo(self) -> int:
        """Rows of context above and below a band that its pixels depend on."""
        detail = DetailSettings(**{k: self.normal_options[k] for k in DETAIL_OPTIONS})
        others = {k: v for k, v in self.normal_options.items() if k not in DETAIL_OPTIONS}
        return NormalSettings(**others).radius + detail.radius

    def bytes_per_pixel(self, channels: int, itemsize: int) -> int:
        """Host working set per pixel: input (and its prepared copy), height, output, alpha."""
        out_bytes = check_bits(self.bits)[1]().itemsize
        return 2 * min(channels, 4) * itemsize + 4 + 2 * 4 * out_bytes

    def output_channels(self, input_channels: int) -> int:
        keeps = self.alpha == "keep" and min(input_channels, 4) in (2, 4)
        return 4 if keeps or self.alpha == "height" else 3

    def convert(self, pixels: np.ndarray, name: str) -> np.ndarray:
        """(H, W, C) image pixels -> the packed map to store, (H, W, 3 or 4)."""
        try:
            data = prepare_image(pixels, name=name, check_finite=False)  # normal_map checks
            packed = normal_map(data.array, bits=self.bits, device=self.device,
                                **self.height_options, **self.normal_options)
        except (TypeError, ValueError) as exc:
            message = str(exc)
            raise ValueError(message if message.startswith(name) else f"{name}: {message}") \
                from None
        if self.alpha == "keep" and data.channels in (2, 4):
            a = data.array[..., data.channels - 1].astype(np.float32) * np.float32(data.scale)
            packed = np.concatenate([packed, _to_depth(a, packed.dtype)[..., None]], axis=2)
        elif self.alpha == "height":
            h = height_from_image(data.array, device=self.device, **self.height_options)
            packed = np.concatenate([packed, _to_depth(h, packed.dtype)[..., None]], axis=2)
        return packed


def _band_rows(reader: ImageReader, y0: int, y1: int, halo: int, edge: str,
               cache: dict[int, np.ndarray]) -> tuple[np.ndarray, int]:
    """The rows a band ``[y0, y1)`` needs, and how many of them lie above ``y0``.

    Inside the image the band gets ``halo`` real rows above and below. At the image's top and
    bottom, ``wrap`` continues with the rows of the other end (wrapping commutes with every
    stage, so the result is exact), while ``clamp`` and ``mirror`` bands simply end there and
    the kernels apply the edge rule themselves, as for the whole image (a padded copy would not
    be exact once a blur runs before the derivative). Rows near the top and bottom are cached,
    so wrap reads the far end once.
    """
    height = reader.height
    if edge == "wrap":
        index = np.mod(np.arange(y0 - halo, y1 + halo), height)
        above = halo
    else:
        index = np.arange(max(0, y0 - halo), min(height, y1 + halo))
        above = y0 - index[0]
    lo, hi = max(0, y0 - halo), min(height, y1 + halo)
    window = reader.read_rows(lo, hi)
    for i in range(lo, hi):
        if i < halo or i >= height - halo:
            cache[i] = window[i - lo]
    rows = []
    for i in index.tolist():
        if lo <= i < hi:
            rows.append(window[i - lo])
        else:
            if i not in cache:
                cache[i] = reader.read_rows(i, i + 1)[0]
            rows.append(cache[i])
    return np.stack(rows), above


def convert_file(input_path, output_path, *, bits: int = 8, alpha: str = "none",
                 overwrite: bool = False, png_compression: int = PNG_COMPRESSION,
                 max_memory: int = DEFAULT_MAX_MEMORY, tile_rows: int | None = None,
                 cancel: threading.Event | None = None, source: str = "luminance",
                 srgb: bool = False, invert: bool = False, strength: float = DEFAULT_STRENGTH,
                 filter: str = "sobel3", edge: str = "wrap", convention: str = "opengl",
                 invert_x: bool = False, invert_y: bool = False, blur: float = 0.0,
                 detail=None, flatten: float | None = None, dequantize: bool = False,
                 device=None) -> str:
    """Read an image file, make its normal map and write it (atomically).

    Images whose working set would exceed ``max_memory`` bytes (or any image when ``tile_rows``
    is given) are processed in horizontal bands with a halo as wide as the filter needs, read
    and written scanline by scanline; the result is identical, pixel for pixel, to the
    whole-image result for every filter and edge mode.

    Parameters
    ----------
    input_path, output_path : str or os.PathLike
        Input image and output file (the extension picks the format, see
        :func:`heightnorm.write_image`). The output must not be the input.
    bits : {8, 16, 32}
        Bit depth of the stored map (32: float, for .exr or .tif).
    alpha : {"none", "keep", "height"}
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
    source, srgb, invert, strength, filter, edge, convention, invert_x, invert_y, device
        See :func:`heightnorm.normal_map`.
    blur, detail, flatten, dequantize
        Detail controls on the height, see :func:`heightnorm.normal_map`.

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
    check_choice("alpha", alpha, ALPHA_MODES)
    check_bits(bits)
    NormalSettings(strength, filter, edge, convention, invert_x, invert_y)
    DetailSettings(blur, detail, flatten, dequantize)
    normal_options = dict(strength=strength, filter=filter, edge=edge, convention=convention,
                          invert_x=invert_x, invert_y=invert_y, blur=blur, detail=detail,
                          flatten=flatten, dequantize=dequantize)
    if tile_rows is not None:
        check_int("tile_rows", tile_rows, low=1)
    check_int("max_memory", max_memory, low=1)
    job = _Job(bits, alpha, dict(source=source, srgb=srgb, invert=invert), normal_options, device)
    check_output_path(input_path, output_path, overwrite=overwrite)
    name = os.fspath(input_path)

    def stop_requested():
        if cancel is not None and cancel.is_set():
            raise Cancelled(f"{name}: cancelled")

    with ImageReader(input_path) as reader:
        try:
            height_weights(min(reader.channels, 4), source)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        height, width = reader.height, reader.width
        per_row = width * job.bytes_per_pixel(reader.channels, reader.dtype.itemsize)
        whole = tile_rows is None and per_row * height <= max_memory
        writer_args = dict(height=height, width=width,
                           channels=job.output_channels(reader.channels),
                           dtype=check_bits(bits)[1], bits=bits, overwrite=overwrite,
                           png_compression=png_compression)
        if whole:
            packed = job.convert(reader.read_all(), name)
            stop_requested()
            with ImageWriter(output_path, **writer_args) as writer:
                writer.write_rows(0, packed)
            return "whole"
        halo = job.halo
        band = tile_rows or max(1, max_memory // per_row - 2 * halo)
        cache: dict[int, np.ndarray] = {}
        with ImageWriter(output_path, **writer_args) as writer:
            for y0 in range(0, height, band):
                stop_requested()
                y1 = min(height, y0 + band)
                rows, above = _band_rows(reader, y0, y1, halo, edge, cache)
                packed = job.convert(rows, name)
                writer.write_rows(y0, packed[above:above + (y1 - y0)])
        return "bands"


@dataclass
class BatchResult:
    """Outcome of :func:`convert_batch`: lists of (input, output or message)."""

    converted: list[tuple[Path, Path]]
    skipped: list[tuple[Path, str]]
    failed: list[tuple[Path, str]]


def convert_batch(pairs, *, jobs: int | None = None, skip_existing: bool = False,
                  on_done=None, cancel: threading.Event | None = None,
                  errors=(ValueError, TypeError, OSError), **options) -> BatchResult:
    """Convert many (input, output) pairs with ``jobs`` worker threads.

    Reading, computing and writing of different files overlap; each thread has its own OpenCL
    queue and kernels. A file that fails is recorded with its message and the batch goes on.

    Parameters
    ----------
    pairs : iterable of (path, path)
        Inputs and their outputs.
    jobs : int, optional
        Worker threads (default: the number of CPU cores).
    skip_existing : bool
        Skip (rather than fail) pairs whose output exists, unless ``overwrite=True``.
    on_done : callable, optional
        Called in the calling thread as ``on_done(input, status, detail)`` after each file, with
        status "converted", "skipped" or "failed".
    cancel : threading.Event, optional
        Set it to stop: files not started are dropped, running ones stop before writing.
    errors : tuple of exception types
        Exceptions recorded as a failed file; others propagate.
    **options
        Options of :func:`convert_file`.

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.batch.files import convert_batch
    >>> d = tempfile.mkdtemp()
    >>> heightnorm.write_image(os.path.join(d, "a.png"), np.zeros((8, 8), np.uint8))
    >>> r = convert_batch([(os.path.join(d, "a.png"), os.path.join(d, "a_n.png")),
    ...                    (os.path.join(d, "missing.png"), os.path.join(d, "m_n.png"))], jobs=2)
    >>> len(r.converted), len(r.failed)
    (1, 1)
    """
    pairs = [(Path(i), Path(o)) for i, o in pairs]
    jobs = jobs or os.cpu_count() or 1
    check_int("jobs", jobs, low=1)
    cancel = cancel or threading.Event()
    result = BatchResult([], [], [])
    overwrite = options.get("overwrite", False)
    todo = []
    for inp, out in pairs:
        if skip_existing and not overwrite and out.exists():
            result.skipped.append((inp, f"{out}: already exists"))
            if on_done:
                on_done(inp, "skipped", f"{out}: already exists")
        else:
            todo.append((inp, out))

    def run(inp, out):
        if cancel.is_set():
            raise Cancelled(f"{inp}: cancelled")
        convert_file(inp, out, cancel=cancel, **options)
        return out

    executor = ThreadPoolExecutor(max_workers=min(jobs, max(1, len(todo))),
                                  thread_name_prefix="heightnorm")
    try:
        futures = {executor.submit(run, inp, out): inp for inp, out in todo}
        for future in as_completed(futures):
            inp = futures[future]
            try:
                out = future.result()
            except Cancelled:
                continue
            except errors as exc:
                result.failed.append((inp, str(exc)))
                if on_done:
                    on_done(inp, "failed", str(exc))
            else:
                result.converted.append((inp, out))
                if on_done:
                    on_done(inp, "converted", str(out))
    except BaseException:
        cancel.set()
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    return result
