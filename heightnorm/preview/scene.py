"""The preview's device work: textures and mesh in buffers, the camera, one launch per image."""

from __future__ import annotations

import math

import numpy as np
import pyopencl as cl

from ..cl.constants import PREVIEW_LANES, SCENE_LAYOUT, scene_offsets
from ..cl.launch import enqueue, typed_kernel
from ..cl.runtime import Runtime
from ..mesh.primitives import Mesh, cube_mesh, quad_mesh, sphere_mesh
from .settings import PreviewSettings
from .textures import _Texture

#: Eye on the +z axis at this distance; the field of view frames each shape's radius at FILL of
#: the smaller image side.
EYE_DISTANCE = 5.0
FILL = 0.9

#: Offsets into the kernel's ``scene`` array (heightnorm.cl.constants.SCENE_LAYOUT).
_SC = scene_offsets()
#: Scalar argument types (None: a buffer) of the preview kernels.
_NORMAL_TEXTURE_ARGS = (None, None, np.int32, np.float32, np.float32, np.float32, np.float32)
_ALBEDO_TEXTURE_ARGS = (None, None, np.int32, np.float32, np.int32)
#: dst, width, height, scene, normal map (buffer, width, height), albedo and occlusion (the
#: same), five mesh buffers, rings, segments.
_PREVIEW_ARGS = ((None, np.int32, np.int32, None) + (None, np.int32, np.int32) * 3
                 + (None,) * 5 + (np.int32, np.int32))


def _mesh_for(shape: str, aspect: float) -> Mesh:
    if shape == "quad":
        return quad_mesh(aspect=float(aspect))
    if shape == "sphere":
        return sphere_mesh()
    return cube_mesh()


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

    def _hold(self, buffer: cl.Buffer) -> cl.Buffer:
        """Keep ``buffer`` alive as long as the scene: kernels do not own their arguments."""
        self._keep.append(buffer)
        return buffer

    def _input(self, array: np.ndarray) -> cl.Buffer:
        self._keep.append(array)  # zero-copy buffers wrap the array
        return self._hold(self.rt.input_buffer(array))

    def _source(self, tex: _Texture) -> cl.Buffer:
        return tex.buffer if tex.buffer is not None else self._input(tex.array)

    def _normal(self, tex, settings, wait_for):
        if tex is None:
            return None
        h, w = tex.shape
        dst = self._hold(self.rt.scratch_buffer(h * w * 16))
        s = settings.strength
        sy = s if settings.convention == "opengl" else -s
        kernel = typed_kernel(self.rt, "preview/preview", f"normal_texture_{tex.type_name}",
                              _NORMAL_TEXTURE_ARGS)
        args = (self._source(tex), dst, tex.channels, tex.scale, tex.bias, s, sy)
        self.events.append(enqueue(self.rt, kernel, args, (h * w,), wait_for=wait_for))
        return dst, w, h

    def _flat_normal(self):
        return self._input(np.array([0.0, 0.0, 1.0, 0.0], np.float32)), 1, 1

    def _albedo(self, tex, srgb):
        if tex is None:
            return self._input(np.array([1.0, 1.0, 1.0, 0.0], np.float32)), 1, 1
        h, w = tex.shape
        dst = self._hold(self.rt.scratch_buffer(h * w * 16))
        kernel = typed_kernel(self.rt, "preview/preview", f"albedo_texture_{tex.type_name}",
                              _ALBEDO_TEXTURE_ARGS)
        args = (self._source(tex), dst, tex.channels, tex.scale, int(srgb))
        self.events.append(enqueue(self.rt, kernel, args, (4 * h * w,)))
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
        scene = np.zeros(_SC["SC_COUNT"], np.float32)

        def put(name: str, values) -> None:
            values = np.ravel(values)
            assert values.size == SCENE_LAYOUT[name], name
            scene[_SC[name]:_SC[name] + values.size] = values

        put("SC_OBJECT", inverse)
        put("SC_WORLD", world)
        put("SC_NORMAL", inverse.T)
        put("SC_EYE_OBJ", inverse @ eye)
        put("SC_EYE_Z", EYE_DISTANCE)
        put("SC_PIXEL", tan_half / min(width, height))  # pixel offsets are doubled in the kernel
        put("SC_LIGHT", light)
        put("SC_AMBIENT", s.ambient)
        put("SC_SPECULAR", s.specular)
        put("SC_SHININESS", s.shininess)
        put("SC_BACKGROUND", s.background)
        return scene

    def enqueue(self, out: np.ndarray, *, light, flat: bool = False) -> tuple:
        """Render into ``out`` (H, W, 3 uint8); returns ``(buffer, events)`` for reading back."""
        width, height = self.settings.size
        normal = self.flat if (flat or self.normal is None) else self.normal
        scene = self._input(self.scene_array(light))
        dst = self._hold(self.rt.output_buffer(out))
        kernel = typed_kernel(self.rt, "preview/preview", f"preview_{self.mesh.kind}",
                              _PREVIEW_ARGS)
        args = (dst, width, height, scene, *normal, *self.albedo, *self.occlusion,
                *self.mesh_buffers,
                self.mesh.rings, self.mesh.segments)
        groups = (width + PREVIEW_LANES - 1) // PREVIEW_LANES
        event = enqueue(self.rt, kernel, args, (groups, height), wait_for=self.events or None)
        return dst, [event]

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
            for out, dst, events in panels:
                self.rt.read_into(out, dst, wait_for=events)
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
