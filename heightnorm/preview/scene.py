"""The preview's device work: textures and mesh in buffers, the camera, one launch per image."""

from __future__ import annotations

import math

import numpy as np
import pyopencl as cl

from ..cl.runtime import Runtime
from ..mesh.primitives import Mesh, cube_mesh, quad_mesh, sphere_mesh
from .settings import PreviewSettings
from .textures import _Texture

#: Eye on the +z axis at this distance; the field of view frames each shape's radius at FILL of
#: the smaller image side.
EYE_DISTANCE = 5.0
FILL = 0.9

_SC_COUNT = 41  # kernels/preview/preview.cl SC_COUNT
_LANES = 8  # kernels/preview/preview.cl PV_LANES: pixels per work-item


def _mesh_for(shape: str, aspect: float) -> Mesh:
    if shape == "quad":
        return quad_mesh(aspect=float(aspect))
    if shape == "sphere":
        return sphere_mesh()
    return cube_mesh()



class _Scene:
    """Prepared textures and mesh buffers on one device, rendered with any light."""

    def __init__(self, rt: Runtime, settings: PreviewSettings, normal: _Texture | None,
                 albedo: _Texture | None, albedo_srgb: bool, mesh: Mesh, wait_for=None):
        self.rt = rt
        self.settings = settings
        self.mesh = mesh
        self.events = []
        self._keep = []  # buffers and the host arrays they wrap, alive until the scene goes
        self.normal = self._normal(normal, settings, wait_for)
        self.flat = self._flat_normal()
        self.albedo = self._albedo(albedo, albedo_srgb)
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
