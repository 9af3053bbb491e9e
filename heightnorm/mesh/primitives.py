"""Triangle meshes for the lighting preview: a quad, a UV sphere, a cube (tangents: .tangents).

Mesh preparation runs on the host in numpy: it is a few thousand vertices, computed once.

Conventions shared by every mesh here:

- Object space is right-handed, +x right, +y up, +z toward the viewer (the camera looks down -z).
- Triangles are counter-clockwise seen from outside (the front side).
- Texture coordinates (u, v) have u along the image's columns (left to right) and v *up* the
  image (v = 0 is the bottom row, v = 1 the top row), so the bitangent dP/dv points the way an
  OpenGL (Y+, "green up") normal map's green channel does. Coordinates outside [0, 1] wrap.
- Tangents are (x, y, z, w): a unit vector along dP/du, orthogonal to the vertex normal, and the
  handedness w = +1 or -1 with B = w * cross(N, T) along dP/dv (w = -1 where the UVs are mirrored).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .tangents import compute_tangents

__all__ = ["Mesh", "cube_mesh", "quad_mesh", "sphere_mesh"]

#: Rings and segments of the preview's UV sphere.
SPHERE_RINGS = 48
SPHERE_SEGMENTS = 96
#: Half the edge length of the preview's cube.
CUBE_HALF_SIZE = 0.6


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh with per-vertex normals, UVs and tangents (read-only arrays).

    ``kind`` and ``rings``/``segments`` tell the preview kernel how the mesh is laid out (the
    sphere kernel finds a pixel's triangle from the UV grid); ``frame_radius`` is the radius the
    camera frames.
    """

    kind: str
    positions: np.ndarray  #: float32 (N, 3)
    normals: np.ndarray  #: float32 (N, 3), unit
    uvs: np.ndarray  #: float32 (N, 2)
    triangles: np.ndarray  #: int32 (M, 3), counter-clockwise seen from outside
    tangents: np.ndarray  #: float32 (N, 4), from :func:`compute_tangents`
    frame_radius: float = 1.0
    rings: int = 0
    segments: int = 0


def _mesh(kind, positions, normals, uvs, triangles, **extra) -> Mesh:
    positions = np.ascontiguousarray(positions, np.float32)
    normals = np.ascontiguousarray(normals, np.float32)
    uvs = np.ascontiguousarray(uvs, np.float32)
    triangles = np.ascontiguousarray(triangles, np.int32)
    tangents = compute_tangents(positions, normals, uvs, triangles)
    for array in (positions, normals, uvs, triangles, tangents):
        array.setflags(write=False)
    return Mesh(kind, positions, normals, uvs, triangles, tangents, **extra)


@functools.lru_cache(maxsize=16)
def quad_mesh(*, aspect: float = 1.0) -> Mesh:
    """A camera-facing quad in the z = 0 plane, normal +z, two triangles.

    Its longer half-extent is 1; ``aspect`` is width / height (a map's aspect, so it is not
    stretched). UV (0, 0) is the bottom-left corner, (1, 1) the top-right.

    Examples
    --------
    >>> from heightnorm.mesh.primitives import quad_mesh
    >>> quad_mesh().positions.tolist()
    [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
    """
    if isinstance(aspect, bool) or not isinstance(aspect, (int, float)) \
            or not 1e-4 <= aspect <= 1e4:
        raise ValueError(f"aspect must be a number in [1e-4, 1e4], not {aspect!r}")
    hx, hy = (1.0, 1.0 / aspect) if aspect >= 1 else (aspect, 1.0)
    positions = [[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]]
    normals = [[0, 0, 1]] * 4
    uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
    return _mesh("quad", positions, normals, uvs, [[0, 1, 2], [0, 2, 3]], frame_radius=1.0)


def sphere_triangle_index(ring: int, segment: int, second: int, rings: int, segments: int) -> int:
    """Index in :func:`sphere_mesh`'s triangle list of cell (ring, segment)'s triangle.

    ``second`` = 1 picks the second triangle of a cell between two rings (the caps have one).
    The preview kernel computes the same index.
    """
    if ring == 0:
        return segment
    if ring == rings - 1:
        return segments + 2 * (rings - 2) * segments + segment
    return segments + 2 * ((ring - 1) * segments + segment) + second


@functools.lru_cache(maxsize=16)
def sphere_mesh(*, rings: int = SPHERE_RINGS, segments: int = SPHERE_SEGMENTS) -> Mesh:
    """A unit UV sphere around the y axis (poles at y = +1 and -1).

    Vertex (i, j), i = 0..rings (north to south), j = 0..segments, is ``i * (segments + 1) + j``
    at polar angle ``theta = pi * i / rings`` and longitude ``phi = 2 pi j / segments - pi``:
    ``(sin theta sin phi, cos theta, sin theta cos phi)``, so j = segments / 2 faces the camera
    (+z) and the seam (j = 0 and j = segments, duplicated) is at the back. ``u = 2 j / segments -
    0.5``: the texture repeats twice around the equator (square texels there) and the hemisphere
    facing the camera shows it once, u = 0 to 1 from left to right; ``v = 1 - i / rings``. The
    pole vertices are duplicated per segment, each with the u of its cell's middle.

    Cell (r, s) spans rings r..r+1 and segments s..s+1; the caps (r = 0 and r = rings - 1) are one
    triangle each, the other cells two, split along the diagonal from (r, s) to (r+1, s+1); see
    :func:`sphere_triangle_index` for the order.

    Examples
    --------
    >>> from heightnorm.mesh.primitives import sphere_mesh
    >>> m = sphere_mesh(rings=4, segments=8)
    >>> m.positions.shape, m.triangles.shape
    ((45, 3), (48, 3))
    """
    for name, value, low in (("rings", rings, 2), ("segments", segments, 3)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= 4096:
            raise ValueError(f"{name} must be an integer in [{low}, 4096], not {value!r}")
    i = np.arange(rings + 1)[:, None]
    j = np.arange(segments + 1)[None, :]
    theta = np.pi * i / rings
    phi = 2.0 * np.pi * (j % segments) / segments - np.pi  # seam columns bitwise equal
    sin_t = np.where((i == 0) | (i == rings), 0.0, np.sin(theta))
    cos_t = np.where(i == 0, 1.0, np.where(i == rings, -1.0, np.cos(theta)))
    x = sin_t * np.sin(phi)
    z = sin_t * np.cos(phi)
    y = np.broadcast_to(cos_t, x.shape)
    positions = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    u = np.broadcast_to(2.0 * j / segments - 0.5, x.shape).copy()
    pole_u = 2.0 * (np.arange(segments + 1) + 0.5) / segments - 0.5
    u[0] = pole_u
    u[rings] = pole_u
    v = np.broadcast_to(1.0 - i / rings, x.shape)
    uvs = np.stack([u, v], axis=-1).reshape(-1, 2)

    def vid(a, b):
        return a * (segments + 1) + b

    tris = []
    for r in range(rings):
        for s in range(segments):
            c00, c01, c10, c11 = vid(r, s), vid(r, s + 1), vid(r + 1, s), vid(r + 1, s + 1)
            if r == 0:
                tris.append((c00, c10, c11))
            elif r == rings - 1:
                tris.append((c00, c10, c01))
            else:
                tris.append((c00, c10, c11))
                tris.append((c00, c11, c01))
    triangles = np.array(tris, np.int32)
    # Same order as sphere_triangle_index (rows emitted ring by ring, caps one per segment).
    return _mesh("sphere", positions, positions, uvs, triangles, frame_radius=1.0,
                 rings=rings, segments=segments)


# Cube faces: (outward normal, u direction, v direction); u, v as seen from outside the face.
_CUBE_FACES = (
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),  # front
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)),  # right
    ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),  # back
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),  # left
    ((0, 1, 0), (1, 0, 0), (0, 0, -1)),  # top
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),  # bottom
)


@functools.lru_cache(maxsize=4)
def cube_mesh(*, half_size: float = CUBE_HALF_SIZE) -> Mesh:
    """An axis-aligned cube centred at the origin: 6 faces, 24 vertices, 12 triangles.

    Each face carries the whole texture, u to the right and v up as seen from outside the face
    (the top face as seen from above with the front edge at the bottom).

    Examples
    --------
    >>> from heightnorm.mesh.primitives import cube_mesh
    >>> cube_mesh().triangles.shape
    (12, 3)
    """
    if isinstance(half_size, bool) or not isinstance(half_size, (int, float)) \
            or not 0 < half_size <= 1e3:
        raise ValueError(f"half_size must be a number in (0, 1000], not {half_size!r}")
    positions, normals, uvs, triangles = [], [], [], []
    for normal, du, dv in _CUBE_FACES:
        n, a, b = (np.array(vec, np.float64) for vec in (normal, du, dv))
        base = len(positions)
        for cu, cv in ((0, 0), (1, 0), (1, 1), (0, 1)):
            positions.append(half_size * (n + (2 * cu - 1) * a + (2 * cv - 1) * b))
            normals.append(n)
            uvs.append((cu, cv))
        triangles += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return _mesh("cube", positions, normals, uvs, triangles,
                 frame_radius=float(half_size) * np.sqrt(3.0))
