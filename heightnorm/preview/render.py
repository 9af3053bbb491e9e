"""Lighting preview: a normal map rendered on a lit quad, UV sphere or cube (kernels/preview/).

The camera sits on the +z axis looking at the origin (perspective, +x right, +y up, +z toward
the viewer); the object is rotated by yaw, pitch and roll and lit by one directional light given
in that camera space. Shading is ambient + Lambert diffuse + Blinn-Phong specular in linear light,
times an optional albedo texture, written as sRGB-encoded 8-bit RGB (see the kernel's header for
the exact formula).
"""

from __future__ import annotations

import numpy as np

from ..cl.runtime import get_runtime
from ..maps.pipeline import check_bits, launch_normal_map
from ..settings import DEFAULT_STRENGTH, MapSettings
from ..validate import check_bool, check_int
from .scene import _mesh_for, _orbit, _Scene
from .settings import (
    _OPTION_NAMES,
    DEFAULT_AMBIENT,
    DEFAULT_BACKGROUND,
    DEFAULT_LIGHT,
    DEFAULT_SHININESS,
    DEFAULT_SIZE,
    DEFAULT_SPECULAR,
    FLOAT_ENCODINGS,
    MAX_FRAMES,
    SHAPES,
    PreviewSettings,
)
from .textures import _albedo_texture, _image_array, _normal_texture, _Texture

__all__ = ["DEFAULT_LIGHT", "FLOAT_ENCODINGS", "SHAPES", "normal_map_with_preview",
           "render_preview", "render_preview_frames"]


def _prepare(normal_map, albedo, albedo_srgb, float_encoding, options) -> tuple:
    settings = PreviewSettings(**options)
    normal = _normal_texture(normal_map, float_encoding)
    tex = _albedo_texture(albedo)
    check_bool("albedo_srgb", albedo_srgb)
    shape = normal.shape if normal is not None else (tex.shape if tex is not None else (1, 1))
    return settings, normal, tex, _mesh_for(settings.shape, shape[1] / shape[0])


def _check_frames(frames) -> int:
    return check_int("frames", frames, low=1, high=MAX_FRAMES)


# -- public API ---------------------------------------------------------------------------------

def render_preview(normal_map, *, albedo=None, shape: str = "quad",
                   light=DEFAULT_LIGHT, yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0,
                   size=DEFAULT_SIZE, convention: str = "opengl", strength: float = 1.0,
                   ambient: float = DEFAULT_AMBIENT, specular: float = DEFAULT_SPECULAR,
                   shininess: float = DEFAULT_SHININESS, background=DEFAULT_BACKGROUND,
                   compare: bool = False, float_encoding: str = "unit", albedo_srgb: bool = True,
                   occlusion=None, device=None, mesh=None) -> np.ndarray:
    """Render a normal map on a lit, normal-mapped quad, sphere or cube.

    Each pixel's ray is intersected with the mesh's triangles; the hit triangle's vertex
    normals, tangents and UVs are interpolated, the tangent frame is re-orthonormalised
    (Gram-Schmidt, ``B = w * cross(N, T)``), the map is sampled bilinearly with wrapping and
    unpacked as ``normalize(2p - 1)``, and the result is shaded in linear light::

        rgb = albedo * (ambient + (1 - ambient) * max(n.L, 0)) + specular * max(n.H, 0)**shininess

    (the specular term only where ``n.L > 0``; ``H = normalize(L + V)``, V toward the eye),
    clamped, sRGB-encoded and rounded to 8 bits. Pixels that miss the object get ``background``.

    Parameters
    ----------
    normal_map : ndarray or None
        Tangent-space normal map, (H, W, 3), (H, W, 4) (the fourth channel is ignored) or
        (H, W, 2) (z rebuilt as ``sqrt(1 - x^2 - y^2)``), of

        - uint8 or uint16: packed, ``p / (2**bits - 1)`` unpacked as ``normalize(2p - 1)``
          (what :func:`heightnorm.normal_map` returns for bits 8 and 16);
        - float16/32/64: unit normals in [-1, 1] (``float_encoding="unit"``, as returned by
          :func:`heightnorm.height_to_normal`), or packed ``(n + 1) / 2`` in [0, 1]
          (``float_encoding="packed"``, as returned by ``normal_map(bits=32)`` and stored in
          float files).

        None renders the mesh's own (interpolated vertex) normals: the surface without relief.
    albedo : ndarray, optional
        Colour texture (H, W), (H, W, 1) grey, (H, W, 2) grey + alpha, (H, W, 3) RGB or
        (H, W, 4) RGBA (alpha is ignored), uint8, uint16 or float in [0, 1]; it may differ in
        size from the normal map (both span the same UVs). Default: white.
    shape : {"quad", "sphere", "cube"}
        The mesh: a camera-facing quad with the map's aspect ratio filling most of the frame
        (one-sided: turned away it is not drawn); a UV sphere around the vertical axis, whose
        front hemisphere shows the texture once (it repeats twice around the equator); a cube
        with the whole texture on each face.
    light : sequence of 3 floats
        Direction *toward* the light in camera space: +x right, +y up, +z toward the viewer
        (normalised; need not be unit length). Default (-0.5, 0.5, 1): upper left, in front.
    yaw, pitch, roll : float
        Object rotation in degrees, applied in this order: yaw about the vertical axis (positive
        turns the front to the right, showing the left side), pitch about the horizontal axis
        (positive tilts the front down, showing the top), roll about the view axis (positive is
        counter-clockwise). Normals are transformed by the inverse-transpose of this world
        matrix, tangents by the matrix itself.
    size : (int, int)
        Output size as (width, height) in pixels, each 1 to 16384. The object is framed to the
        smaller side.
    convention : {"opengl", "directx"}
        How the map's green channel reads: OpenGL (Y+, green up) or DirectX (Y-, green down; y
        is negated before use).
    strength : float
        Scales the map's tangent-space x and y (its tilt) before normalising: 1 shows it as
        stored, 0 flat, 2 exaggerated, negative inverted.
    ambient : float
        Fraction of the albedo seen where the light does not reach, in [0, 1] (default 0.08);
        diffuse light adds ``(1 - ambient) * max(n.L, 0)``.
    specular, shininess : float
        Blinn-Phong highlight intensity (>= 0, default 0.2) and exponent (> 0, default 40).
    background : (int, int, int)
        sRGB 8-bit colour of pixels that miss the object.
    compare : bool
        Return two panels side by side, (H, 2W, 3): left the mesh's own normals (no map), right
        normal-mapped, with the same albedo and light.
    float_encoding : {"unit", "packed"}
        How a float ``normal_map`` is encoded (see above); ignored for integer maps.
    albedo_srgb : bool
        The albedo is sRGB-encoded (default, as colour textures are) and is decoded to linear
        before filtering and shading; False takes its values as linear.
    occlusion : ndarray, optional
        Ambient occlusion (H, W) in [0, 1] (float, or uint8/uint16 scaled to [0, 1]), as
        :func:`heightnorm.ambient_occlusion` returns; it multiplies the ambient and diffuse
        terms (sampled bilinearly over the same UVs; any size). Default: none (1).
    device : pyopencl.Device or str, optional
        OpenCL device (see :func:`heightnorm.cl.runtime.resolve_device`).
    mesh : str, os.PathLike or TriangleMesh, optional
        Render on this mesh instead of ``shape`` (see :mod:`heightnorm.preview.mesh`).

    Returns
    -------
    ndarray
        uint8 (height, width, 3) sRGB image, or (height, 2 * width, 3) with ``compare``.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> flat = np.zeros((8, 8, 3), np.float32); flat[..., 2] = 1
    >>> img = heightnorm.render_preview(flat, shape="sphere", size=(64, 48))
    >>> img.shape, img.dtype
    ((48, 64, 3), dtype('uint8'))
    >>> img[0, 0].tolist()  # background
    [38, 40, 44]
    """
    options = dict(shape=shape, light=light, yaw=yaw, pitch=pitch, roll=roll, size=size,
                   convention=convention, strength=strength, ambient=ambient, specular=specular,
                   shininess=shininess, background=background)
    if mesh is not None:  # the user's mesh: heightnorm/preview/mesh.py
        if occlusion is not None:
            raise ValueError("occlusion is not supported with mesh= (the built-in shapes only)")
        from .mesh import render_mesh_preview
        return render_mesh_preview(normal_map, mesh=mesh, albedo=albedo, albedo_srgb=albedo_srgb,
                                   float_encoding=float_encoding, compare=compare,
                                   device=device, **options)
    check_bool("compare", compare)
    settings, normal, tex, mesh = _prepare(normal_map, albedo, albedo_srgb, float_encoding,
                                           options)
    scene = _Scene(get_runtime(device), settings, normal, tex, albedo_srgb, mesh,
                   occlusion=_occlusion_array(occlusion))
    return scene.render([settings.light], compare=bool(compare))[0]


def _occlusion_array(occlusion) -> np.ndarray | None:
    """An AO image as float32 (H, W) in [0, 1], validated; None stays None."""
    if occlusion is None:
        return None
    array = _image_array("occlusion", occlusion, (1,))[..., 0]
    if array.dtype.kind == "u":
        return array.astype(np.float32) / np.float32(np.iinfo(array.dtype).max)
    return np.clip(array, 0.0, 1.0)


def render_preview_frames(normal_map, *, frames: int = 24, compare: bool = False,
                          **options) -> list[np.ndarray]:
    """Render an animation: the light circles the object about the view axis.

    Frame k has the ``light`` direction turned by ``360 * k / frames`` degrees counter-clockwise
    about the z axis (toward the viewer), so it keeps its elevation; frame 0 is
    :func:`render_preview` with the same options. The textures are prepared once.

    Parameters
    ----------
    normal_map
        See :func:`render_preview`.
    frames : int
        Number of frames, 1 to 1000.
    compare : bool
        Each frame holds the flat and normal-mapped panels side by side.
    **options
        Any keyword option of :func:`render_preview`.

    Returns
    -------
    list of ndarray
        ``frames`` uint8 (H, W, 3) images (W doubled with ``compare``).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> flat = np.zeros((4, 4, 3), np.uint8) + np.uint8([128, 128, 255])
    >>> frames = heightnorm.render_preview_frames(flat, frames=4, size=(32, 32))
    >>> len(frames), frames[0].shape
    (4, (32, 32, 3))
    """
    frames = _check_frames(frames)
    check_bool("compare", compare)
    if options.get("mesh") is not None:  # the user's mesh: heightnorm/preview/mesh.py
        if options.pop("occlusion", None) is not None:
            raise ValueError("occlusion is not supported with mesh= (the built-in shapes only)")
        from .mesh import render_mesh_preview
        return render_mesh_preview(normal_map, frames=frames, compare=compare, **options)
    options.pop("mesh", None)
    extra = {k: options.pop(k) for k in ("albedo", "albedo_srgb", "float_encoding", "device",
                                         "occlusion")
             if k in options}
    unknown = sorted(set(options) - set(_OPTION_NAMES))
    if unknown:
        raise TypeError(f"render_preview_frames() got unexpected keyword argument(s): "
                        f"{', '.join(unknown)}")
    settings, normal, tex, mesh = _prepare(normal_map, extra.get("albedo"),
                                           extra.get("albedo_srgb", True),
                                           extra.get("float_encoding", "unit"), options)
    scene = _Scene(get_runtime(extra.get("device")), settings, normal, tex,
                   extra.get("albedo_srgb", True), mesh,
                   occlusion=_occlusion_array(extra.get("occlusion")))
    return scene.render(_orbit(settings.light, frames), compare=bool(compare))


def normal_map_with_preview(image, *, bits: int = 8, source: str = "luminance",
                            srgb: bool = False, invert: bool = False,
                            strength: float = DEFAULT_STRENGTH, filter: str = "sobel3",
                            edge: str = "wrap", convention: str = "opengl",
                            invert_x: bool = False, invert_y: bool = False,
                            blur: float = 0.0, detail=None, flatten: float | None = None,
                            dequantize: bool = False, preview=None,
                            device=None) -> tuple[np.ndarray, np.ndarray]:
    """Make a normal map and its lighting preview in one pass on the device.

    The packed map that :func:`heightnorm.normal_map` computes stays on the device and is the
    preview kernel's input (same runtime and queue, no host round trip); both are read back at
    the end. The preview reads the map in the convention it was made in.

    Parameters
    ----------
    image, bits, source, srgb, invert, strength, filter, edge, convention, invert_x, invert_y
    blur, detail, flatten, dequantize
        See :func:`heightnorm.normal_map`.
    preview : dict, optional
        Keyword options of :func:`render_preview` other than ``normal_map``, ``convention``,
        ``float_encoding`` and ``device`` (for example ``{"shape": "sphere", "albedo": image}``;
        note its ``strength`` is the preview's tilt scale, default 1).
    device : pyopencl.Device or str, optional
        OpenCL device for both.

    Returns
    -------
    packed : ndarray
        Exactly ``normal_map(image, ...)``.
    preview : ndarray
        Exactly ``render_preview(packed, convention=convention, **preview)``.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> h = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> packed, img = heightnorm.normal_map_with_preview(h, preview={"size": (40, 30)})
    >>> packed.shape, img.shape
    ((32, 32, 3), (30, 40, 3))
    """
    options = dict(preview or {})
    if preview is not None and not isinstance(preview, dict):
        raise TypeError(f"preview must be a dict of render_preview options, not "
                        f"{type(preview).__name__}")
    for name in ("normal_map", "convention", "float_encoding", "device"):
        if name in options:
            raise TypeError(f"preview must not contain {name!r} (it follows from the map)")
    albedo = options.pop("albedo", None)
    albedo_srgb = options.pop("albedo_srgb", True)
    compare = options.pop("compare", False)
    check_bool("compare", compare)
    unknown = sorted(set(options) - set(_OPTION_NAMES))
    if unknown:
        raise TypeError(f"preview has unknown option(s): {', '.join(unknown)}")
    map_settings = MapSettings.from_options(
        bits=bits, source=source, srgb=srgb, invert=invert, strength=strength, filter=filter,
        edge=edge, convention=convention, invert_x=invert_x, invert_y=invert_y, blur=blur,
        detail=detail, flatten=flatten, dequantize=dequantize)
    options["convention"] = convention
    settings = PreviewSettings(**options)
    tex = _albedo_texture(albedo)
    check_bool("albedo_srgb", albedo_srgb)
    output, _ = check_bits(bits)
    rt, packed, buffer, events, check = launch_normal_map(image, map_settings, device=device,
                                                          device_reads=True)
    h, w = packed.shape[:2]
    scale = {"u8": 2.0 / 255.0, "u16": 2.0 / 65535.0, "f32": 2.0}[output]
    normal = _Texture(output, (h, w), 3, scale, -1.0, buffer=buffer)
    mesh = _mesh_for(settings.shape, w / h)
    scene = _Scene(rt, settings, normal, tex, albedo_srgb, mesh, wait_for=events)
    image_out = scene.render([settings.light], compare=bool(compare))[0]
    rt.read_into(packed, buffer, wait_for=events)
    check()
    return packed, image_out
