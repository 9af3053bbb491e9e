"""The public normal-map functions: height -> unit normals, image -> packed map (numpy or dask).

Each builds its :class:`~heightnorm.settings.MapSettings` once from its keyword options and
hands it to the device work (:mod:`.pipeline`, :mod:`.normals_launch`, whose docstring states
the exact contract) or, for dask arrays, to :mod:`heightnorm.batch.daskarray`.
"""

from __future__ import annotations

import numpy as np

from ..batch.daskarray import is_dask_array, lazy_normals
from ..cl.constants import EDGES
from ..cl.runtime import get_runtime, host_empty
from ..settings import CONVENTIONS, DEFAULT_STRENGTH, FILTERS, MapSettings
from .detail import FLOAT_LEVEL, enqueue_detail
from .normals_launch import _check_finite, _nonfinite_flag, enqueue_normals
from .pipeline import launch_normal_map

__all__ = ["CONVENTIONS", "DEFAULT_STRENGTH", "EDGES", "FILTERS", "height_to_normal",
           "normal_map"]


def _prepare_height(height) -> np.ndarray:
    if not isinstance(height, np.ndarray):
        raise TypeError(f"height must be a numpy array, not {type(height).__name__}")
    if height.dtype.kind != "f" or height.dtype.itemsize not in (2, 4, 8):
        hint = " (use normal_map() or height_from_image() for integer images)" \
            if height.dtype.kind in "ui" else ""
        raise TypeError(f"height must be a float16/32/64 array, not {height.dtype}{hint}")
    if height.ndim != 2:
        raise ValueError(f"height must be a 2-D (H, W) array, not {height.ndim}-D with shape "
                         f"{height.shape}")
    if height.size == 0:
        raise ValueError(f"height has no pixels (shape {height.shape})")
    if height.size >= 2**31:
        raise ValueError("height has more than 2**31 - 1 pixels; process it in bands")
    # NaN and infinity are found by the kernels (or on the host after them, see _check_finite).
    return np.ascontiguousarray(height, dtype=np.float32)


def height_to_normal(height, *, strength: float = DEFAULT_STRENGTH, filter: str = "sobel3",
                     edge: str = "wrap", convention: str = "opengl", invert_x: bool = False,
                     invert_y: bool = False, blur: float = 0.0, detail=None,
                     flatten: float | None = None, dequantize: bool = False,
                     device=None) -> np.ndarray:
    """Compute unit tangent-space normals from a height map.

    Parameters
    ----------
    height : ndarray or dask.array.Array
        (H, W) float array of heights (any float dtype; finite). A dask array gives a lazy dask
        array, computed block by block with a halo (identical to the in-memory result).
    strength : float
        Gain ``s`` on the slopes; negative inverts the relief. Default 8.
    filter : {"sobel3", "central", "scharr3", "prewitt3", "sobel5", "prewitt5"}
        Derivative filter, normalised so a unit ramp gives a slope of exactly 1.
    edge : {"wrap", "clamp", "mirror"}
        Neighbours beyond the border: tileable wrap, repeated border pixel, or reflection about
        the border pixel.
    convention : {"opengl", "directx"}
        OpenGL (Y+, green up): ``normalize(-s*dx, s*dy, 1)``; DirectX (Y-): y negated.
    invert_x, invert_y : bool
        Negate the x or y component after the convention is applied.
    blur : float
        Gaussian sigma in pixels applied to the height first (0: off); against photo noise.
    detail : sequence of 4 floats, optional
        Weights of the detail bands, fine to large (bands between the height and its Gaussians
        of sigma 1, 2, 4, 8 pixels); None or all ones: off. See :mod:`heightnorm.maps.detail`.
    flatten : float, optional
        Subtract the height's Gaussian of this sigma first (removes baked-in shading); None: off.
    dequantize : bool
        Smooth the staircase of 8-bit heights, moving each pixel by at most half a level
        (float heights are taken to be 8-bit levels, 1/255).
    device : pyopencl.Device or str, optional
        OpenCL device (see :func:`heightnorm.cl.runtime.resolve_device`).

    Returns
    -------
    ndarray
        float32 (H, W, 3) unit normals.

    Notes
    -----
    The detail options act on the height in the order dequantize, flatten, blur, detail bands,
    before the derivative filter; :func:`heightnorm.filter_height` returns that height.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> ramp = np.tile(np.arange(8, dtype=np.float32) * 0.1, (8, 1))
    >>> n = heightnorm.height_to_normal(ramp, strength=10, edge="clamp")
    >>> n[4, 4].round(4)  # slope 0.1 * 10 = 1: tilted 45 degrees towards -x
    array([-0.7071,  0.    ,  0.7071], dtype=float32)
    """
    settings = MapSettings.from_options(
        strength=strength, filter=filter, edge=edge, convention=convention, invert_x=invert_x,
        invert_y=invert_y, blur=blur, detail=detail, flatten=flatten, dequantize=dequantize)
    if is_dask_array(height):
        if height.dtype.kind != "f":
            raise TypeError(f"height must be a float array, not {height.dtype}")
        return lazy_normals(height, kind="height", settings=settings, device=device)
    return normals_from_height(height, settings, device=device)


def normals_from_height(height, settings: MapSettings, *, device=None) -> np.ndarray:
    """:func:`height_to_normal` of an in-memory ``height`` with ``settings`` (its normals and
    detail stages)."""
    height = _prepare_height(height)
    rt = get_runtime(device)
    out = host_empty(height.shape + (3,), np.float32)
    src = rt.input_buffer(height)
    dst = rt.output_buffer(out)
    flag = _nonfinite_flag(rt)
    heights, waits = enqueue_detail(rt, src, height.shape, settings.detail,
                                    edge=settings.normals.edge, level=FLOAT_LEVEL)
    dst, events = enqueue_normals(rt, heights, dst, height.shape, settings.normals, "normals",
                                  wait_for=waits, nonfinite=flag)
    rt.read_into(out, dst, wait_for=events)
    _check_finite(rt, flag, height, "height")
    return out


def normal_map(image, *, bits: int = 8, source: str = "luminance", srgb: bool = False,
               invert: bool = False, strength: float = DEFAULT_STRENGTH, filter: str = "sobel3",
               edge: str = "wrap", convention: str = "opengl", invert_x: bool = False,
               invert_y: bool = False, blur: float = 0.0, detail=None,
               flatten: float | None = None, dequantize: bool = False,
               device=None) -> np.ndarray:
    """Turn an image or height map into a packed tangent-space normal map, all on the device.

    Equivalent to ``pack_normals(height_to_normal(height_from_image(image, ...), ...), bits=bits)``
    without host round trips between the stages (and with fewer roundings: the kernels pack the
    normal before it is rounded to float32, so a component within float32 rounding of a tie may
    be one level apart; about one in a million at 8 bits, one in a few thousand at 16 bits).

    Parameters
    ----------
    image : ndarray or dask.array.Array
        (H, W) or (H, W, C) uint8, uint16 or float image; see :func:`height_from_image`. A dask
        array gives a lazy dask array (the channel axis must fit one chunk; it is rechunked).
    bits : {8, 16, 32}
        8 or 16: round-to-nearest of ``(n + 1) / 2 * (2**bits - 1)`` as uint8/uint16;
        32: float32 ``(n + 1) / 2``.
    source, srgb, invert
        Height extraction, see :func:`height_from_image`.
    strength, filter, edge, convention, invert_x, invert_y, device
        See :func:`height_to_normal`.
    blur, detail, flatten, dequantize
        Detail controls on the extracted height, see :func:`height_to_normal`. ``dequantize``
        works in levels of the input (1/255 for 8-bit, 1/65535 for 16-bit, 1/255 assumed for
        float images), in the sRGB-encoded domain with ``srgb``.

    Returns
    -------
    ndarray
        (H, W, 3) packed normal map of uint8, uint16 or float32.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> heightnorm.normal_map(np.zeros((4, 4), np.uint8))[0, 0]
    array([128, 128, 255], dtype=uint8)
    """
    settings = MapSettings.from_options(
        bits=bits, source=source, srgb=srgb, invert=invert, strength=strength, filter=filter,
        edge=edge, convention=convention, invert_x=invert_x, invert_y=invert_y, blur=blur,
        detail=detail, flatten=flatten, dequantize=dequantize)
    if is_dask_array(image):
        return lazy_normals(image, kind="image", settings=settings, device=device)
    return packed_from_image(image, settings, device=device)


def packed_from_image(image, settings: MapSettings, *, device=None) -> np.ndarray:
    """:func:`normal_map` of an in-memory ``image`` with ``settings``."""
    rt, out, dst, events, check = launch_normal_map(image, settings, device=device)
    rt.read_into(out, dst, wait_for=events)
    check()
    return out
