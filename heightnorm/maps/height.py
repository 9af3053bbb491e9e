"""Image -> height: validation of image arrays and the height kernels (kernels/maps/height.cl)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..cl.launch import enqueue, typed_kernel
from ..cl.runtime import Runtime, get_runtime, host_empty
from ..settings import SOURCES, HeightSettings
from ..validate import check_choice

__all__ = ["SOURCES", "height_from_image"]


_LUMINANCE = (0.2126, 0.7152, 0.0722)  # Rec. 709 / sRGB primaries
_TYPE_NAMES = {np.dtype(np.uint8): ("u8", 1.0 / 255.0), np.dtype(np.uint16): ("u16", 1.0 / 65535.0),
               np.dtype(np.float16): ("f16", 1.0), np.dtype(np.float32): ("f32", 1.0)}


@dataclass(frozen=True)
class ImageData:
    """An image array made ready for the height kernels (see :func:`prepare_image`)."""

    array: np.ndarray  #: C-contiguous, native byte order, (H, W, C) with C in 1..4
    type_name: str  #: "u8", "u16", "f16" or "f32": the kernel family
    scale: float  #: multiplies raw values so integers map to [0, 1]

    @property
    def shape(self) -> tuple[int, int]:
        return self.array.shape[:2]

    @property
    def channels(self) -> int:
        return self.array.shape[2]


def prepare_image(image, *, name: str = "image", check_finite: bool = True) -> ImageData:
    """Validate an image array and convert it to a layout the kernels read.

    Accepts (H, W) or (H, W, C) arrays of uint8, uint16, float16, float32 or float64, any memory
    layout or byte order. Channels beyond the fourth are ignored (RGBA first). Float images must
    be finite (checked here unless ``check_finite`` is False, for callers that check later).
    Raises TypeError for other dtypes and ValueError for other shapes.
    """
    if not isinstance(image, np.ndarray):
        if isinstance(image, (list, tuple)):
            image = np.asarray(image)
        else:
            raise TypeError(f"{name} must be a numpy array, not {type(image).__name__}")
    dtype = image.dtype
    if dtype.kind == "f" and dtype.itemsize == 8:
        image = image.astype(np.float32)
    elif dtype.newbyteorder("=") not in _TYPE_NAMES:
        raise TypeError(f"{name} must have dtype uint8, uint16, float16, float32 or float64, "
                        f"not {dtype}")
    if image.ndim == 2:
        image = image[:, :, None]
    if image.ndim != 3:
        raise ValueError(f"{name} must be a 2-D (H, W) or 3-D (H, W, C) array, "
                         f"not {image.ndim}-D with shape {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0 or image.shape[2] == 0:
        raise ValueError(f"{name} has no pixels (shape {image.shape})")
    if image.shape[0] * image.shape[1] >= 2**31:
        raise ValueError(f"{name} has {image.shape[0] * image.shape[1]} pixels; at most 2**31 - 1 "
                         f"fit one call (process it in bands)")
    image = image[:, :, :4]
    image = np.ascontiguousarray(image, dtype=image.dtype.newbyteorder("="))
    if check_finite and image.dtype.kind == "f" and not np.isfinite(image).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    type_name, scale = _TYPE_NAMES[image.dtype]
    return ImageData(image, type_name, scale)


def height_weights(channels: int, source: str) -> tuple[tuple[float, float, float, float], int]:
    """Per-channel weights and mode (0 sum, 1 max, 2 min) of ``source`` on ``channels`` channels."""
    check_choice("source", source, SOURCES)
    has_alpha = channels in (2, 4)
    if source == "alpha":
        if not has_alpha:
            raise ValueError(f"source 'alpha' needs an image with an alpha channel; this one has "
                             f"{channels} channel{'s' if channels > 1 else ''} and no alpha")
        weights = [0.0] * 4
        weights[channels - 1] = 1.0
        return tuple(weights), 0
    if channels < 3:  # grey or grey+alpha: the grey channel is the height for every colour source
        return (1.0, 0.0, 0.0, 0.0), 0
    if source == "max":
        return (0.0, 0.0, 0.0, 0.0), 1
    if source == "min":
        return (0.0, 0.0, 0.0, 0.0), 2
    weights = {"luminance": _LUMINANCE, "average": (1 / 3, 1 / 3, 1 / 3),
               "red": (1.0, 0.0, 0.0), "green": (0.0, 1.0, 0.0), "blue": (0.0, 0.0, 1.0)}[source]
    return (*weights, 0.0), 0


#: Scalar argument types of the height kernels: src, dst, scale, four weights, mode, srgb, invert.
_HEIGHT_ARGS = (None, None) + (np.float32,) * 5 + (np.int32,) * 3


def enqueue_height(rt: Runtime, data: ImageData, src: cl.Buffer, dst: cl.Buffer,
                   settings: HeightSettings, wait_for=None) -> tuple[cl.Buffer, list[cl.Event]]:
    """Launch the height kernel for ``data`` (already in ``src``) writing float heights to
    ``dst``; returns ``(dst, events)``."""
    source, srgb, invert = settings.source, settings.srgb, settings.invert
    weights, mode = height_weights(data.channels, source)
    name = f"height_{data.type_name}_c{data.channels}" + ("" if srgb else "_linear")
    kernel = typed_kernel(rt, "maps/height", name, _HEIGHT_ARGS,
                          (f"HN_TYPE_{data.type_name}", f"HN_CHANNELS={data.channels}"))
    npix = data.shape[0] * data.shape[1]
    args = (src, dst, data.scale, *weights, mode, int(srgb), int(invert))
    return dst, [enqueue(rt, kernel, args, (npix,), wait_for=wait_for)]


def height_from_image(image, *, source: str = "luminance", srgb: bool = False,
                      invert: bool = False, device=None) -> np.ndarray:
    """Turn an image into a float32 height map.

    Parameters
    ----------
    image : ndarray
        (H, W) or (H, W, C) array of uint8, uint16, float16, float32 or float64. Integer images are
        scaled to [0, 1] by the maximum of their dtype; float images pass through unscaled.
        Channels: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA (further channels are ignored).
    source : {"luminance", "average", "max", "min", "red", "green", "blue", "alpha"}
        How channels combine. "luminance" uses Rec. 709 weights (0.2126, 0.7152, 0.0722). A grey
        image is its own height for every colour source; "alpha" needs an alpha channel.
    srgb : bool
        Decode the colour channels from sRGB to linear before combining them.
    invert : bool
        Return ``1 - h`` (dark is high).
    device : pyopencl.Device or str, optional
        OpenCL device (see :func:`heightnorm.cl.runtime.resolve_device`).

    Returns
    -------
    ndarray
        float32 (H, W) heights.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> rgb = np.zeros((2, 2, 3), np.uint8); rgb[..., 1] = 255
    >>> round(float(heightnorm.height_from_image(rgb)[0, 0]), 4)
    0.7152
    """
    data = prepare_image(image)
    settings = HeightSettings(source, srgb, invert)
    height_weights(data.channels, source)  # validate before any OpenCL work
    rt = get_runtime(device)
    out = host_empty(data.shape, np.float32)
    src = rt.input_buffer(data.array)
    dst = rt.output_buffer(out)
    _, events = enqueue_height(rt, data, src, dst, settings)
    rt.read_into(out, dst, wait_for=events)
    return out
