"""File-level conversion: one image file -> one normal-map file (used by the CLI and batches)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .height import check_choice, height_from_image, prepare_image
from .io import read_image, write_image
from .normals import DEFAULT_STRENGTH, normal_map

__all__ = ["ALPHA_MODES", "convert_file", "default_output_path"]

#: ``alpha`` choices: RGB only, the input's alpha carried over, or the height stored in alpha.
ALPHA_MODES = ("none", "keep", "height")


def default_output_path(input_path, *, out_dir=None, suffix: str = "_normal",
                        extension: str = ".png") -> Path:
    """``<out_dir or input folder>/<input stem><suffix><extension>``.

    Examples
    --------
    >>> from heightnorm.files import default_output_path
    >>> str(default_output_path("tex/rock.jpg"))
    'tex/rock_normal.png'
    """
    input_path = Path(input_path)
    folder = Path(out_dir) if out_dir is not None else input_path.parent
    return folder / f"{input_path.stem}{suffix}{extension}"


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _to_depth(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Unit-range float values as ``dtype`` (rounded for integers, clipped to [0, 1])."""
    values = np.clip(values.astype(np.float32, copy=False), 0.0, 1.0)
    if np.dtype(dtype).kind == "u":
        scale = np.iinfo(dtype).max
        return (values * np.float32(scale) + np.float32(0.5)).astype(dtype)
    return values.astype(dtype)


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


def convert_file(input_path, output_path, *, bits: int = 8, alpha: str = "none",
                 overwrite: bool = False, png_compression: int | None = None,
                 source: str = "luminance", srgb: bool = False, invert: bool = False,
                 strength: float = DEFAULT_STRENGTH, filter: str = "sobel3", edge: str = "wrap",
                 convention: str = "opengl", invert_x: bool = False, invert_y: bool = False,
                 blur: float = 0.0, detail=None, flatten: float | None = None,
                 dequantize: bool = False, device=None) -> np.ndarray:
    """Read an image file, make its normal map and write it (atomically).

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
    png_compression : int, optional
        zlib level for PNG output (default: fast, see :data:`heightnorm.io.PNG_COMPRESSION`).
    source, srgb, invert, strength, filter, edge, convention, invert_x, invert_y, device
        See :func:`heightnorm.normal_map`.
    blur, detail, flatten, dequantize
        Detail controls on the height, see :func:`heightnorm.normal_map`.

    Returns
    -------
    ndarray
        The array written, (H, W, 3 or 4).

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> from heightnorm.files import convert_file
    >>> folder = tempfile.mkdtemp()
    >>> heightnorm.write_image(os.path.join(folder, "h.png"), np.zeros((8, 8), np.uint8))
    >>> convert_file(os.path.join(folder, "h.png"), os.path.join(folder, "n.png"))[0, 0]
    array([128, 128, 255], dtype=uint8)
    """
    check_choice("alpha", alpha, ALPHA_MODES)
    check_output_path(input_path, output_path, overwrite=overwrite)
    image = read_image(input_path)
    try:
        data = prepare_image(image, name=str(input_path))
    except (TypeError, ValueError) as exc:
        raise ValueError(str(exc)) from None
    height_options = dict(source=source, srgb=srgb, invert=invert)
    try:
        packed = normal_map(data.array, bits=bits, strength=strength, filter=filter, edge=edge,
                            convention=convention, invert_x=invert_x, invert_y=invert_y,
                            blur=blur, detail=detail, flatten=flatten, dequantize=dequantize,
                            device=device, **height_options)
    except ValueError as exc:
        raise ValueError(f"{input_path}: {exc}") from None
    if alpha == "keep" and data.channels in (2, 4):
        a = data.array[..., data.channels - 1].astype(np.float32) * np.float32(data.scale)
        packed = np.concatenate([packed, _to_depth(a, packed.dtype)[..., None]], axis=2)
    elif alpha == "height":
        h = height_from_image(data.array, device=device, **height_options)
        packed = np.concatenate([packed, _to_depth(h, packed.dtype)[..., None]], axis=2)
    kwargs = {} if png_compression is None else {"png_compression": png_compression}
    write_image(output_path, packed, bits=bits, overwrite=overwrite, **kwargs)
    return packed
