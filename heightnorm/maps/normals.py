"""Height -> tangent-space normals (kernels/maps/normals.cl), and the fused image -> packed map pipeline.

Contract: dx, dy estimate dh/dcolumn and dh/drow in height units per pixel (every filter is
normalised so a ramp ``a*column + b*row`` gives exactly ``(a, b)``). OpenGL (Y+):
``n = normalize(-s*dx, +s*dy, 1)``; DirectX (Y-): ``normalize(-s*dx, -s*dy, 1)``; ``invert_x`` and
``invert_y`` then negate x and y. The host folds all of that into two gains ``kx``, ``ky``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..batch.daskarray import is_dask_array, lazy_normals
from .detail import FLOAT_LEVEL, DetailSettings, enqueue_detail
from .height import SOURCES, ImageData, enqueue_height, height_weights, prepare_image
from ..cl.constants import EDGES
from ..validate import check_choice, check_real
from ..cl.runtime import Runtime, get_runtime, host_empty

__all__ = ["CONVENTIONS", "DEFAULT_STRENGTH", "EDGES", "FILTERS", "height_to_normal",
           "normal_map"]

#: Filter name -> radius in pixels.
FILTERS = {"central": 1, "sobel3": 1, "scharr3": 1, "prewitt3": 1, "sobel5": 2, "prewitt5": 2}
#: Filters whose normaliser is a power of two, which the vector kernels fold into kx, ky for
#: packed outputs (FOLD_* in kernels/maps/normals_vec.cl).
_FOLDED_NORMS = {"central": 0.5, "sobel3": 1 / 8, "scharr3": 1 / 32, "sobel5": 1 / 128}
CONVENTIONS = ("opengl", "directx")
#: Default gain on the slope. An 8-bit photo texture's neighbouring pixels differ by a few levels,
#: slopes of ~0.01-0.03 per pixel; 8 tilts those by ~5-15 degrees, the look of the GIMP plugin's
#: Sobel at scale 1 (its effective gain is 8 in these units).
DEFAULT_STRENGTH = 8.0

_BITS = {8: ("u8", np.uint8), 16: ("u16", np.uint16), 32: ("f32", np.float32)}

#: Which kernels run: "auto" uses the 16-pixels-per-work-item kernels of normals_vec.cl on CPU
#: devices (several times faster on PoCL) and the per-pixel kernels of normals.cl on others;
#: "vector" and "pixel" force one layout (the tests run both). Results are identical.
KERNEL_LAYOUT = "auto"
#: Work-items per work-group along x for the vector kernels (16 pixels each), fixed so that
#: PoCL compiles one work-group function for every image size.
_VECTOR_GROUP = 64
#: Work-group size of the fused colour kernels (TILE_CHUNKS, TILE_BLOCKS in
#: kernels/maps/normals_vec.cl).
_COLOUR_GROUP = (16, 2)
#: Output rows per work-item of the vector kernels (ITEM_ROWS in kernels/maps/normals_vec.cl).
_ITEM_ROWS = 8


@dataclass(frozen=True)
class NormalSettings:
    """Validated options of the normals stage; ``gains`` folds them into the kernel's kx, ky."""

    strength: float = DEFAULT_STRENGTH
    filter: str = "sobel3"
    edge: str = "wrap"
    convention: str = "opengl"
    invert_x: bool = False
    invert_y: bool = False

    def __post_init__(self):
        object.__setattr__(self, "strength", check_real("strength", self.strength, low=-1e6,
                                                        high=1e6))
        check_choice("filter", self.filter, tuple(FILTERS))
        check_choice("edge", self.edge, tuple(EDGES))
        check_choice("convention", self.convention, CONVENTIONS)

    @property
    def radius(self) -> int:
        return FILTERS[self.filter]

    @property
    def gains(self) -> tuple[float, float]:
        kx = -self.strength * (-1.0 if self.invert_x else 1.0)
        ky = self.strength * (1.0 if self.convention == "opengl" else -1.0)
        ky *= -1.0 if self.invert_y else 1.0
        return kx, ky


def _border_rects(width: int, height: int, r: int) -> list[tuple[int, int, int, int]]:
    """(x, y, w, h) rectangles covering the pixels whose footprint leaves the image."""
    if width <= 2 * r or height <= 2 * r:
        return [(0, 0, width, height)]
    return [(0, 0, width, r), (0, height - r, width, r),
            (0, r, r, height - 2 * r), (width - r, r, r, height - 2 * r)]


def _vector_gains(settings: NormalSettings, output: str) -> tuple[float, float] | None:
    """kx, ky as the vector kernels take them, or None where they cannot give the same bits."""
    kx, ky = (np.float32(g) for g in settings.gains)
    norm = _FOLDED_NORMS.get(settings.filter)
    if norm is None or output == "normals":
        return kx, ky
    tiny = np.finfo(np.float32).tiny
    folded = []
    for k in (kx, ky):
        f = k * np.float32(norm)  # exact unless it underflows
        if k != 0 and (abs(f) < tiny or f / np.float32(norm) != k):
            return None
        folded.append(f)
    return tuple(folded)


def _vector_layout(rt: Runtime, settings: NormalSettings, output: str) -> bool:
    if KERNEL_LAYOUT == "pixel" or (KERNEL_LAYOUT == "auto" and not rt.cpu):
        return False
    # Byte packing assumes little-endian words; absurdly small strengths cannot be folded.
    return rt.little_endian and _vector_gains(settings, output) is not None


def _enqueue_vector(rt: Runtime, source: str, src: "cl.Buffer", source_args: tuple,
                    out: "cl.Buffer", shape: tuple[int, int], settings: NormalSettings,
                    output: str, wait_for=None, nonfinite=None) -> list["cl.Event"]:
    """Launch normals_vec.cl's kernels for ``source`` ("f32" heights, or a "u8"/"u16" grey
    image with ``source_args`` = (scale, invert)) over ``shape`` (H, W)."""
    if nonfinite is not None:
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(0), 0, 4,
                                           wait_for=wait_for)]
    if source == "f32":
        source_args = (nonfinite if nonfinite is not None
                       else rt.reusable_buffer("nonfinite-ignored", 4),)
    height, width = shape
    kx, ky = _vector_gains(settings, output)
    defines = (f"HN_FILTER={settings.filter}", f"HN_OUTPUT={output}")
    if source != "f32":
        defines += (f"HN_SOURCE_{source}",)
    base = f"normals_{settings.filter}_{output}_{source}"
    args = (src, out, np.int32(width), np.int32(height), kx, ky,
            np.int32(EDGES[settings.edge])) + tuple(source_args)
    if width < 16:  # narrower than one vector: one pixel per work-item
        kernel = rt.kernel("maps/normals_vec", base + "_edge", defines)
        kernel.set_args(*args)
        return [cl.enqueue_nd_range_kernel(rt.queue, kernel, (width, height), None,
                                           wait_for=wait_for)]
    kernel = rt.kernel("maps/normals_vec", base + "_x16", defines)
    kernel.set_args(*args)
    chunks = -(-width // 16)
    group = _VECTOR_GROUP
    rows = -(-height // _ITEM_ROWS)
    return [cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-chunks // group) * group, rows),
                                       (group, 1), wait_for=wait_for)]


def _enqueue_colour(rt: Runtime, data: ImageData, src: "cl.Buffer", weights, invert: bool,
                    out: "cl.Buffer", settings: NormalSettings, output: str) -> list["cl.Event"]:
    """Launch normals_vec.cl's fused colour kernel: an 8/16-bit RGB(A) image's weighted-sum
    height (height.cl's, without sRGB decoding) and the normals in one pass."""
    height, width = data.shape
    kx, ky = _vector_gains(settings, output)
    source = f"{data.type_name}c{data.channels}"
    kernel = rt.kernel("maps/normals_vec", f"normals_{settings.filter}_{output}_{source}_x16",
                       (f"HN_FILTER={settings.filter}", f"HN_OUTPUT={output}",
                        f"HN_SOURCE_{source}"))
    kernel.set_args(src, out, np.int32(width), np.int32(height), kx, ky,
                    np.int32(EDGES[settings.edge]), np.float32(data.scale),
                    *(np.float32(w) for w in weights), np.int32(bool(invert)))
    chunks, blocks = -(-width // 16), -(-height // _ITEM_ROWS)
    gx, gy = _COLOUR_GROUP
    return [cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-chunks // gx) * gx,
                                                          -(-blocks // gy) * gy), (gx, gy))]


def enqueue_normals(rt: Runtime, heights: "cl.Buffer", out: "cl.Buffer", shape: tuple[int, int],
                    settings: NormalSettings, output: str, wait_for=None,
                    nonfinite=None) -> list["cl.Event"]:
    """Launch the normals kernels over ``shape`` (H, W); ``output`` is normals/u8/u16/f32.

    ``nonfinite``, an optional 4-byte buffer, ends up non-zero when the heights may hold NaN or
    infinity; the caller then checks them on the host (see :func:`_check_finite`).
    """
    if _vector_layout(rt, settings, output):
        return _enqueue_vector(rt, "f32", heights, (), out, shape, settings, output, wait_for,
                               nonfinite)
    if nonfinite is not None:  # the per-pixel kernels do not check: leave it to the host
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(1), 0, 4,
                                           wait_for=wait_for)]
    height, width = shape
    r = settings.radius
    kx, ky = settings.gains
    base = f"normals_{settings.filter}_{output}"
    args = (heights, out, np.int32(width), np.int32(height), np.float32(kx), np.float32(ky))
    events = []
    if width > 2 * r and height > 2 * r:
        kernel = rt.kernel("maps/normals", base + "_interior")
        kernel.set_args(*args)
        events.append(cl.enqueue_nd_range_kernel(
            rt.queue, kernel, (width - 2 * r, height - 2 * r), None, global_work_offset=(r, r),
            wait_for=wait_for))
    kernel = rt.kernel("maps/normals", base + "_border")
    kernel.set_args(*args, np.int32(EDGES[settings.edge]))
    for x, y, w, h in _border_rects(width, height, r):
        events.append(cl.enqueue_nd_range_kernel(
            rt.queue, kernel, (w, h), None, global_work_offset=(x, y), wait_for=wait_for))
    return events


def _nonfinite_flag(rt: Runtime) -> "cl.Buffer":
    """This thread's 4-byte buffer for the ``nonfinite`` argument of the enqueue functions."""
    return rt.reusable_buffer("nonfinite", 4)


def _check_finite(rt: Runtime, flag: "cl.Buffer", array: np.ndarray, name: str) -> None:
    """After the kernels: raise if ``flag`` is set and ``array`` holds NaN or infinity."""
    value = np.zeros(1, np.int32)
    cl.enqueue_copy(rt.queue, value, flag, is_blocking=True)
    if value[0] and not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or infinite values")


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
    settings = NormalSettings(strength, filter, edge, convention, invert_x, invert_y)
    detail_settings = DetailSettings(blur, detail, flatten, dequantize)
    if is_dask_array(height):
        if height.dtype.kind != "f":
            raise TypeError(f"height must be a float array, not {height.dtype}")
        return lazy_normals(height, kind="height", halo=settings.radius + detail_settings.radius,
                            edge=edge, dtype=np.float32, options=dict(
                                strength=strength, filter=filter, edge=edge,
                                convention=convention, invert_x=invert_x, invert_y=invert_y,
                                blur=blur, detail=detail, flatten=flatten,
                                dequantize=dequantize, device=device))
    height = _prepare_height(height)
    rt = get_runtime(device)
    out = host_empty(height.shape + (3,), np.float32)
    src = rt.input_buffer(height)
    dst = rt.output_buffer(out)
    flag = _nonfinite_flag(rt)
    heights, waits = enqueue_detail(rt, src, height.shape, detail_settings, edge=edge,
                                    level=FLOAT_LEVEL)
    events = enqueue_normals(rt, heights, dst, height.shape, settings, "normals",
                             wait_for=waits, nonfinite=flag)
    rt.read_into(out, dst, wait_for=events)
    _check_finite(rt, flag, height, "height")
    return out


def check_bits(bits) -> tuple[str, np.dtype]:
    """Kernel output name and dtype for ``bits`` (8, 16 or 32)."""
    if isinstance(bits, bool) or bits not in _BITS:
        raise ValueError(f"bits must be 8, 16 or 32, not {bits!r}")
    return _BITS[bits]


def enqueue_normal_map(rt: Runtime, data: ImageData, src: "cl.Buffer", out: "cl.Buffer", *,
                       output: str, source: str, srgb: bool, invert: bool,
                       settings: NormalSettings,
                       detail_settings: DetailSettings | None = None,
                       nonfinite=None) -> list["cl.Event"]:
    """Image in ``src`` -> packed normals in ``out``: height, detail and normals kernels, on the
    device.

    With the vector kernels and no detail stage, an image without sRGB decoding skips the height
    pass: uint8 and uint16 grey images go through fused kernels that compute each height where
    it is read, RGB(A) ones (weighted-sum sources) through fused kernels that convert a tile of
    heights into local memory first (both the same float operations as kernels/maps/height.cl);
    float32 grey heights are read as they are. ``nonfinite`` as for :func:`enqueue_normals` (it
    concerns float images only).
    """
    detailed = detail_settings is not None and detail_settings.active
    fused = not detailed and not srgb and _vector_layout(rt, settings, output)
    if fused and data.channels in (3, 4) and data.type_name in ("u8", "u16") \
            and data.shape[1] >= 16:
        weights, mode = height_weights(data.channels, source)
        if mode == 0:
            return _enqueue_colour(rt, data, src, weights, invert, out, settings, output)
    if fused and data.channels == 1:
        if data.type_name in ("u8", "u16"):
            return _enqueue_vector(rt, data.type_name, src,
                                   (np.float32(data.scale), np.int32(bool(invert))), out,
                                   data.shape, settings, output, nonfinite=nonfinite)
        if data.type_name == "f32" and not invert and output != "normals":
            # height.cl would turn -0.0 into +0.0, which changes no packed value.
            return _enqueue_vector(rt, "f32", src, (), out, data.shape, settings, output,
                                   nonfinite=nonfinite)
    wait_for = None
    if nonfinite is not None:  # the height pass does not check: leave it to the host
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(1), 0, 4)]
    heights = rt.reusable_buffer("heights", data.shape[0] * data.shape[1] * 4)
    event = enqueue_height(rt, data, src, heights, source=source, srgb=srgb, invert=invert,
                           wait_for=wait_for)
    waits = [event]
    if detailed:
        level = data.scale if data.type_name in ("u8", "u16") else FLOAT_LEVEL
        heights, waits = enqueue_detail(rt, heights, data.shape, detail_settings,
                                        edge=settings.edge, level=level, srgb=srgb,
                                        invert=invert, wait_for=waits)
    return [event] + enqueue_normals(rt, heights, out, data.shape, settings, output,
                                     wait_for=waits)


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
    options = dict(bits=bits, source=source, srgb=srgb, invert=invert, strength=strength,
                   filter=filter, edge=edge, convention=convention, invert_x=invert_x,
                   invert_y=invert_y, blur=blur, detail=detail, flatten=flatten,
                   dequantize=dequantize, device=device)
    if is_dask_array(image):
        check_bits(bits)
        check_choice("source", source, SOURCES)
        halo = (NormalSettings(strength, filter, edge, convention, invert_x, invert_y).radius
                + DetailSettings(blur, detail, flatten, dequantize).radius)
        return lazy_normals(image, kind="image", halo=halo, edge=edge,
                            dtype=check_bits(bits)[1], options=options)
    rt, out, dst, events, check = launch_normal_map(image, **options)
    rt.read_into(out, dst, wait_for=events)
    check()
    return out


def launch_normal_map(image, *, bits: int, source: str, srgb: bool, invert: bool,
                      strength: float, filter: str, edge: str, convention: str, invert_x: bool,
                      invert_y: bool, blur: float, detail, flatten, dequantize: bool, device,
                      device_reads: bool = False):
    """Validate and enqueue :func:`normal_map`'s work without reading the result back.

    Returns ``(runtime, out, buffer, events, check)``: ``buffer`` will hold the packed map once
    ``events`` complete (``runtime.read_into(out, buffer, wait_for=events)`` fetches it), so
    later kernels on the same queue can use it in place; ``check()``, called after that, raises
    the ValueError for NaN or infinity in a float image. ``device_reads`` makes the buffer
    readable by kernels.
    """
    output, dtype = check_bits(bits)
    settings = NormalSettings(strength, filter, edge, convention, invert_x, invert_y)
    detail_settings = DetailSettings(blur, detail, flatten, dequantize)
    data = prepare_image(image, check_finite=False)  # float images: see _check_finite
    height_weights(data.channels, source)  # validate before any OpenCL work
    rt = get_runtime(device)
    out = host_empty(data.shape + (3,), dtype)
    src = rt.input_buffer(data.array)
    dst = rt.output_buffer(out, device_reads=device_reads)
    flag = _nonfinite_flag(rt) if data.array.dtype.kind == "f" else None
    events = enqueue_normal_map(rt, data, src, dst, output=output, source=source, srgb=srgb,
                                invert=invert, settings=settings,
                                detail_settings=detail_settings, nonfinite=flag)

    def check() -> None:
        if flag is not None:
            _check_finite(rt, flag, data.array, "image")
    return rt, out, dst, events, check
