"""The lighting preview on the user's own mesh (``render_preview(..., mesh=...)``).

The mesh (a path or a :class:`heightnorm.TriangleMesh`) is centred on its bounding sphere,
which the camera frames as it frames the built-in shapes; its tangents are the file's or
MikkTSpace's, decoded in ``kernels/preview/mesh.cl`` the way Blender and Unity decode them
(unnormalised interpolated frame, per-pixel bitangent), so a map baked by
:func:`heightnorm.bake` previews without seams. Pixels are traced through a
:mod:`heightnorm.mesh.bvh` hierarchy; the textures, camera, light and shading are the preview's.
"""

from __future__ import annotations

import os

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime
from ..mesh.bvh import build_bvh
from ..mesh.loading import TriangleMesh, load_mesh
from ..mesh.primitives import Mesh
from . import render

__all__ = ["render_mesh_preview"]

def _preview_mesh(mesh: TriangleMesh, device=None) -> tuple[Mesh, object]:
    """Per-corner arrays centred on the bounding sphere and scaled to radius 1 (which the
    preview's camera frames), as a preview Mesh, and their hierarchy."""
    if mesh.uvs is None:
        raise ValueError(f"{mesh.name or 'mesh'}: has no UVs to show a normal map with")
    centre, radius = mesh.bounding_sphere
    tri = mesh.triangles.astype(np.int64)
    scale = 1.0 / radius if radius > 0 else 1.0
    positions = np.ascontiguousarray(((mesh.positions[tri] - centre) * scale).reshape(-1, 3),
                                     np.float32)
    corners = np.arange(len(positions), dtype=np.int32).reshape(-1, 3)
    preview = Mesh(kind="mesh", positions=positions,
                   normals=np.ascontiguousarray(mesh.normals[tri].reshape(-1, 3)),
                   uvs=np.ascontiguousarray(mesh.uvs[tri].reshape(-1, 2)),
                   triangles=corners,
                   tangents=np.ascontiguousarray(mesh.corner_tangents().reshape(-1, 4)),
                   frame_radius=1.0)
    return preview, build_bvh(positions, corners, device=device)


class _MeshScene(render._Scene):
    """The preview scene with the mesh kernel (hierarchy traced, MikkTSpace decoding)."""

    def __init__(self, rt, settings, normal, albedo, albedo_srgb, mesh: Mesh, bvh):
        super().__init__(rt, settings, normal, albedo, albedo_srgb, mesh)
        self.bvh = bvh
        self.bvh_buffers = [self._input(a) for a in (bvh.nodes, bvh.tris, bvh.tri_index)]
        # the scene array's offsets come with every build (heightnorm.cl.constants)
        self.defines = (bvh.stack_define,)

    def enqueue(self, out: np.ndarray, *, light, flat: bool = False) -> tuple:
        width, height = self.settings.size
        normal = self.flat if (flat or self.normal is None) else self.normal
        scene = self._input(self.scene_array(light))
        dst = self._hold(self.rt.output_buffer(out))
        kernel = self.rt.kernel("preview/mesh", "preview_mesh", self.defines)
        kernel.set_args(dst, np.int32(width), np.int32(height), scene,
                        normal[0], np.int32(normal[1]), np.int32(normal[2]),
                        self.albedo[0], np.int32(self.albedo[1]), np.int32(self.albedo[2]),
                        *self.mesh_buffers[:4], *self.bvh_buffers)
        event = cl.enqueue_nd_range_kernel(self.rt.queue, kernel, (width, height), None,
                                           wait_for=self.events or None)
        return dst, [event]


def _as_mesh(mesh) -> TriangleMesh:
    if isinstance(mesh, TriangleMesh):
        return mesh
    if isinstance(mesh, (str, os.PathLike)):
        return load_mesh(mesh)
    raise TypeError(f"mesh must be a path or a TriangleMesh, not {type(mesh).__name__}")


def render_mesh_preview(normal_map, *, mesh, albedo=None, albedo_srgb=True,
                        float_encoding="unit", compare=False, device=None, frames=None,
                        **options):
    """:func:`heightnorm.render_preview` on ``mesh``: what ``render_preview(mesh=...)`` calls
    (one image), and ``render_preview_frames(mesh=...)`` (a list of ``frames`` images, the
    light circling the view axis).

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> from heightnorm.mesh.loading import TriangleMesh
    >>> quad = TriangleMesh.from_arrays([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]],
    ...     [[0, 1, 2], [0, 2, 3]], uvs=[[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> flat = np.zeros((4, 4, 3), np.float32); flat[..., 2] = 1
    >>> img = heightnorm.render_preview(flat, mesh=quad, size=(32, 32))
    >>> img.shape, img[0, 0].tolist()  # the corner is background
    ((32, 32, 3), [38, 40, 44])
    """
    user = _as_mesh(mesh)
    if not isinstance(compare, (bool, np.bool_)):
        raise TypeError(f"compare must be True or False, not {compare!r}")
    options = dict(options, shape="quad")  # validated as usual; the shape is the mesh
    settings, normal, tex, _ = render._prepare(normal_map, albedo, albedo_srgb, float_encoding,
                                               options)
    preview, bvh = _preview_mesh(user, device)
    scene = _MeshScene(get_runtime(device), settings, normal, tex, albedo_srgb, preview, bvh)
    if frames is None:
        return scene.render([settings.light], compare=bool(compare))[0]
    return scene.render(render._orbit(settings.light, frames), compare=bool(compare))
