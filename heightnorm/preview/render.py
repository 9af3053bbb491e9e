"""Lighting preview: a normal map rendered on a lit quad, UV sphere or cube (kernels/preview/preview.cl).

The camera sits on the +z axis looking at the origin (perspective, +x right, +y up, +z toward
the viewer); the object is rotated by yaw, pitch and roll and lit by one directional light given
in that camera space. Shading is ambient + Lambert diffuse + Blinn-Phong specular in linear light,
times an optional albedo texture, written as sRGB-encoded 8-bit RGB (see the kernel's header for
the exact formula).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..options import check_choice
from ..mesh.primitives import Mesh, cube_mesh, quad_mesh, sphere_mesh
from ..maps.normals import CONVENTIONS, DEFAULT_STRENGTH, check_bits, launch_normal_map
from ..cl.runtime import Runtime, get_runtime

__all__ = ["DEFAULT_LIGHT", "FLOAT_ENCODINGS", "SHAPES", "normal_map_with_preview",
           "render_preview", "render_preview_frames"]

SHAPES = ("quad", "sphere", "cube")
#: Float normal maps: "unit" components in [-1, 1] (height_to_normal, unpack_normals), or
#: "packed" (n + 1) / 2 in [0, 1] (normal_map(bits=32), float image files).
FLOAT_ENCODINGS = ("unit", "packed")
#: Toward the light, camera space: upper left, in front.
DEFAULT_LIGHT = (-0.5, 0.5, 1.0)
DEFAULT_AMBIENT = 0.08
DEFAULT_SPECULAR = 0.2
DEFAULT_SHININESS = 40.0
DEFAULT_BACKGROUND = (38, 40, 44)
DEFAULT_SIZE = (512, 512)
MAX_SIZE = 16384
MAX_FRAMES = 1000

#: Eye on the +z axis at this distance; the field of view frames each shape's radius at FILL of
#: the smaller image side.
EYE_DISTANCE = 5.0
FILL = 0.9

_SC_COUNT = 41  # kernels/preview/preview.cl SC_COUNT
_LANES = 8  # kernels/preview/preview.cl PV_LANES: pixels per work-item
_INTEGER_TYPES = {np.dtype(np.uint8): ("u8", 255.0), np.dtype(np.uint16): ("u16", 65535.0)}


# -- validation ---------------------------------------------------------------------------------

def _real(name: str, value, *, low=-math.inf, high=math.inf, low_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, not {type(value).__name__}")
    value = float(value)
    bad = not math.isfinite(value) or value > high or value < low or (low_open and value == low)
    if bad:
        lo = "(" if low_open else "["
        raise ValueError(f"{name} must be a finite number in {lo}{low:g}, {high:g}], "
                         f"not {value!r}")
    return value


def _vector3(name: str, value) -> tuple[float, float, float]:
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of 3 numbers, not "
                        f"{type(value).__name__}") from None
    if len(items) != 3:
        raise ValueError(f"{name} must have 3 components (x, y, z), not {len(items)}")
    xyz = tuple(_real(f"{name}[{i}]", c) for i, c in enumerate(items))
    length = math.sqrt(sum(c * c for c in xyz))
    if length == 0 or not math.isfinite(length):
        raise ValueError(f"{name} must be a non-zero direction, not {value!r}")
    return tuple(c / length for c in xyz)


def _size(value) -> tuple[int, int]:
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(f"size must be a (width, height) pair, not {type(value).__name__}") \
            from None
    if len(items) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer))
                              for v in items):
        raise ValueError(f"size must be a (width, height) pair of integers, not {value!r}")
    width, height = (int(v) for v in items)
    if not (1 <= width <= MAX_SIZE and 1 <= height <= MAX_SIZE):
        raise ValueError(f"size must be (width, height) with each in [1, {MAX_SIZE}], "
                         f"not {value!r}")
    return width, height


def _background(value) -> tuple[int, int, int]:
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    if len(items) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer))
                              or not 0 <= v <= 255 for v in items):
        raise ValueError(f"background must be 3 integers in [0, 255] (sRGB), not {value!r}")
    return tuple(int(v) for v in items)


@dataclass(frozen=True)
class PreviewSettings:
    """Validated options of one preview (see :func:`render_preview`)."""

    shape: str = "quad"
    light: tuple = DEFAULT_LIGHT
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    size: tuple = DEFAULT_SIZE
    convention: str = "opengl"
    strength: float = 1.0
    ambient: float = DEFAULT_AMBIENT
    specular: float = DEFAULT_SPECULAR
    shininess: float = DEFAULT_SHININESS
    background: tuple = DEFAULT_BACKGROUND

    def __post_init__(self):
        check_choice("shape", self.shape, SHAPES)
        check_choice("convention", self.convention, CONVENTIONS)
        fix = object.__setattr__
        fix(self, "light", _vector3("light", self.light))
        for name in ("yaw", "pitch", "roll"):
            fix(self, name, _real(name, getattr(self, name), low=-1e6, high=1e6))
        fix(self, "size", _size(self.size))
        fix(self, "strength", _real("strength", self.strength, low=-1e4, high=1e4))
        fix(self, "ambient", _real("ambient", self.ambient, low=0.0, high=1.0))
        fix(self, "specular", _real("specular", self.specular, low=0.0, high=1e3))
        fix(self, "shininess", _real("shininess", self.shininess, low=0.0, high=1e4,
                                     low_open=True))
        fix(self, "background", _background(self.background))

    def world_matrix(self) -> np.ndarray:
        """Rotation: yaw about +y, then pitch about +x, then roll about +z (float64 3x3)."""
        y, p, r = (math.radians(a) for a in (self.yaw, self.pitch, self.roll))
        ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
        rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
        return rz @ rx @ ry


_OPTION_NAMES = ("shape", "light", "yaw", "pitch", "roll", "size", "convention", "strength",
                 "ambient", "specular", "shininess", "background")


@dataclass(frozen=True)
class _Texture:
    """A 2-D image as the preview kernels read it: a host array, or a device buffer."""

    type_name: str  #: "u8", "u16" or "f32"
    shape: tuple  #: (H, W)
    channels: int
    scale: float  #: value = raw * scale + bias
    bias: float = 0.0
    array: np.ndarray | None = None
    buffer: "cl.Buffer | None" = None


def _image_array(name: str, value, channels: tuple) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(value).__name__}")
    if value.ndim == 2 and 1 in channels:
        value = value[:, :, None]
    if value.ndim != 3 or value.shape[2] not in channels:
        wanted = ", ".join(f"(H, W, {c})" for c in channels)
        raise ValueError(f"{name} must have shape {wanted}, not {value.shape}")
    if value.shape[0] == 0 or value.shape[1] == 0:
        raise ValueError(f"{name} has no pixels (shape {value.shape})")
    if value.shape[0] * value.shape[1] >= 2**29:
        raise ValueError(f"{name} has {value.shape[0] * value.shape[1]} pixels; the preview "
                         f"takes at most 2**29 - 1")
    dtype = value.dtype.newbyteorder("=")
    if dtype not in _INTEGER_TYPES and dtype.kind != "f":
        raise TypeError(f"{name} must be uint8, uint16 or float, not {value.dtype}")
    if dtype.kind == "f":
        value = np.ascontiguousarray(value, np.float32)
        if not np.isfinite(value).all():
            raise ValueError(f"{name} contains NaN or infinite values")
    else:
        value = np.ascontiguousarray(value, dtype)
    return value


def _normal_texture(normal_map, float_encoding: str) -> _Texture | None:
    check_choice("float_encoding", float_encoding, FLOAT_ENCODINGS)
    if normal_map is None:
        return None
    array = _image_array("normal_map", normal_map, (2, 3, 4))
    if array.dtype.kind == "f":
        if float_encoding == "unit":
            return _Texture("f32", array.shape[:2], array.shape[2], 1.0, 0.0, array)
        return _Texture("f32", array.shape[:2], array.shape[2], 2.0, -1.0, array)
    type_name, top = _INTEGER_TYPES[array.dtype]
    return _Texture(type_name, array.shape[:2], array.shape[2], 2.0 / top, -1.0, array)


def _albedo_texture(albedo) -> _Texture | None:
    if albedo is None:
        return None
    array = _image_array("albedo", albedo, (1, 2, 3, 4))
    if array.dtype.kind == "f":
        return _Texture("f32", array.shape[:2], array.shape[2], 1.0, 0.0, array)
    type_name, top = _INTEGER_TYPES[array.dtype]
    return _Texture(type_name, array.shape[:2], array.shape[2], 1.0 / top, 0.0, array)


def _mesh_for(shape: str, aspect: float) -> Mesh:
    if shape == "quad":
        return quad_mesh(aspect=float(aspect))
    if shape == "sphere":
        return sphere_mesh()
    return cube_mesh()


# -- device work --------------------------------------------------------------------------------

class _Scene:
    """Prepared textures and mesh buffers on one device, rendered with any light."""

    def __init__(self, rt: Runtime, settings: PreviewSettings, normal: _Texture | None,
                 albedo: _Texture | None, albedo_srgb: bool, mesh: Mesh, wait_for=None,
                 occlusion: np.ndarray | None = None):
        self.rt = rt
        self.settings = settings
        self.mesh = mesh
        self.events = []
        self._keep = []  # buffers and the host arrays they wrap, alive until the scene goes
        self.normal = self._normal(normal, settings, wait_for)
        self.flat = self._flat_normal()
        self.albedo = self._albedo(albedo, albedo_srgb)
        self.occlusion = self._occlusion(occlusion)
        self.mesh_buffers = [self._input(a) for a in (mesh.positions, mesh.normals,
                                                          mesh.tangents, mesh.uvs,
                                                          mesh.triangles)]

    def _hold(self, buffer: "cl.Buffer") -> "cl.Buffer":
        """Keep ``buffer`` alive as long as the scene: kernels do not own their arguments."""
        self._keep.append(buffer)
        return buffer

    def _input(self, array: np.ndarray) -> "cl.Buffer":
        self._keep.append(array)  # zero-copy buffers wrap the array
        return self._hold(self.rt.input_buffer(array))

    def _source(self, tex: _Texture) -> "cl.Buffer":
        return tex.buffer if tex.buffer is not None else self._input(tex.array)

    def _normal(self, tex, settings, wait_for):
        if tex is None:
            return None
        h, w = tex.shape
        dst = self._hold(self.rt.scratch_buffer(h * w * 16))
        s = settings.strength
        sy = s if settings.convention == "opengl" else -s
        kernel = self.rt.kernel("preview/preview", f"normal_texture_{tex.type_name}")
        kernel.set_args(self._source(tex), dst, np.int32(tex.channels), np.float32(tex.scale),
                        np.float32(tex.bias), np.float32(s), np.float32(sy))
        self.events.append(cl.enqueue_nd_range_kernel(self.rt.queue, kernel, (h * w,), None,
                                                      wait_for=wait_for))
        return dst, w, h

    def _flat_normal(self):
        return self._input(np.array([0.0, 0.0, 1.0, 0.0], np.float32)), 1, 1

    def _albedo(self, tex, srgb):
        if tex is None:
            return self._input(np.array([1.0, 1.0, 1.0, 0.0], np.float32)), 1, 1
        h, w = tex.shape
        dst = self._hold(self.rt.scratch_buffer(h * w * 16))
        kernel = self.rt.kernel("preview/preview", f"albedo_texture_{tex.type_name}")
        kernel.set_args(self._source(tex), dst, np.int32(tex.channels), np.float32(tex.scale),
                        np.int32(bool(srgb)))
        self.events.append(cl.enqueue_nd_range_kernel(self.rt.queue, kernel, (4 * h * w,),
                                                      None))
        return dst, w, h

    def _occlusion(self, occlusion):
        """(ao, ao, ao, 0) per texel for sample_wrap; a 1x1 texture of 1 when None."""
        if occlusion is None:
            return self._input(np.array([1.0, 1.0, 1.0, 0.0], np.float32)), 1, 1
        texels = np.zeros(occlusion.shape + (4,), np.float32)
        texels[..., :3] = occlusion[..., None]
        return self._input(texels), occlusion.shape[1], occlusion.shape[0]

    def scene_array(self, light) -> np.ndarray:
        s = self.settings
        world = s.world_matrix()
        inverse = np.linalg.inv(world)
        width, height = s.size
        eye = np.array([0.0, 0.0, EYE_DISTANCE])
        r = min(self.mesh.frame_radius, 0.99 * EYE_DISTANCE)
        tan_half = r / math.sqrt(EYE_DISTANCE**2 - r * r) / FILL
        scene = np.zeros(_SC_COUNT, np.float32)
        scene[0:9] = inverse.ravel()
        scene[9:18] = world.ravel()
        scene[18:27] = inverse.T.ravel()
        scene[27:30] = inverse @ eye
        scene[30] = EYE_DISTANCE
        scene[31] = tan_half / min(width, height)  # pixel offsets are doubled in the kernel
        scene[32:35] = light
        scene[35] = s.ambient
        scene[36] = s.specular
        scene[37] = s.shininess
        scene[38:41] = s.background
        return scene

    def enqueue(self, out: np.ndarray, *, light, flat: bool = False) -> tuple:
        """Render into ``out`` (H, W, 3 uint8); returns (buffer, event) for reading back."""
        width, height = self.settings.size
        normal = self.flat if (flat or self.normal is None) else self.normal
        scene = self._input(self.scene_array(light))
        dst = self._hold(self.rt.output_buffer(out))
        kernel = self.rt.kernel("preview/preview", f"preview_{self.mesh.kind}")
        kernel.set_args(dst, np.int32(width), np.int32(height), scene,
                        normal[0], np.int32(normal[1]), np.int32(normal[2]),
                        self.albedo[0], np.int32(self.albedo[1]), np.int32(self.albedo[2]),
                        self.occlusion[0], np.int32(self.occlusion[1]),
                        np.int32(self.occlusion[2]),
                        *self.mesh_buffers, np.int32(self.mesh.rings),
                        np.int32(self.mesh.segments))
        groups = (width + _LANES - 1) // _LANES
        event = cl.enqueue_nd_range_kernel(self.rt.queue, kernel, (groups, height), None,
                                           wait_for=self.events or None)
        return dst, event

    def render(self, lights, *, compare: bool) -> list[np.ndarray]:
        width, height = self.settings.size
        jobs = []
        for light in lights:
            panels = []
            for flat in ((True, False) if compare else (False,)):
                out = np.empty((height, width, 3), np.uint8)
                panels.append((out, *self.enqueue(out, light=light, flat=flat)))
            jobs.append(panels)
        images = []
        for panels in jobs:
            for out, dst, event in panels:
                self.rt.read_into(out, dst, wait_for=[event])
            images.append(panels[0][0] if len(panels) == 1
                          else np.concatenate([p[0] for p in panels], axis=1))
        return images


def _orbit(light: tuple, frames: int) -> list[tuple]:
    """``light`` turned about the view axis (z) in ``frames`` equal steps, counter-clockwise."""
    x, y, z = light
    lights = []
    for k in range(frames):
        a = 2.0 * math.pi * k / frames
        c, s = math.cos(a), math.sin(a)
        lights.append((c * x - s * y, s * x + c * y, z))
    return lights


def _prepare(normal_map, albedo, albedo_srgb, float_encoding, options) -> tuple:
    settings = PreviewSettings(**options)
    normal = _normal_texture(normal_map, float_encoding)
    tex = _albedo_texture(albedo)
    if not isinstance(albedo_srgb, (bool, np.bool_)):
        raise TypeError(f"albedo_srgb must be True or False, not {albedo_srgb!r}")
    shape = normal.shape if normal is not None else (tex.shape if tex is not None else (1, 1))
    return settings, normal, tex, _mesh_for(settings.shape, shape[1] / shape[0])


def _check_frames(frames) -> int:
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) \
            or not 1 <= frames <= MAX_FRAMES:
        raise ValueError(f"frames must be an integer in [1, {MAX_FRAMES}], not {frames!r}")
    return int(frames)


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
    if not isinstance(compare, (bool, np.bool_)):
        raise TypeError(f"compare must be True or False, not {compare!r}")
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
    if not isinstance(compare, (bool, np.bool_)):
        raise TypeError(f"compare must be True or False, not {compare!r}")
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
    if not isinstance(compare, (bool, np.bool_)):
        raise TypeError(f"compare must be True or False, not {compare!r}")
    unknown = sorted(set(options) - set(_OPTION_NAMES))
    if unknown:
        raise TypeError(f"preview has unknown option(s): {', '.join(unknown)}")
    options["convention"] = convention
    settings = PreviewSettings(**options)
    tex = _albedo_texture(albedo)
    if not isinstance(albedo_srgb, (bool, np.bool_)):
        raise TypeError(f"albedo_srgb must be True or False, not {albedo_srgb!r}")
    output, _ = check_bits(bits)
    rt, packed, buffer, events, check = launch_normal_map(
        image, bits=bits, source=source, srgb=srgb, invert=invert, strength=strength,
        filter=filter, edge=edge, convention=convention, invert_x=invert_x, invert_y=invert_y,
        blur=blur, detail=detail, flatten=flatten, dequantize=dequantize, device=device,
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
