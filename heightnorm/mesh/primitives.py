"""Triangle meshes for the lighting preview (a quad, a UV sphere, a cube) and their tangents.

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

__all__ = ["Mesh", "compute_tangents", "cube_mesh", "quad_mesh", "sphere_mesh"]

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


def _check_array(name: str, value, columns: int, kind: str) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(value).__name__}")
    if value.ndim != 2 or value.shape[1] != columns:
        raise ValueError(f"{name} must have shape (N, {columns}), not {value.shape}")
    if kind == "f" and value.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a numeric array, not {value.dtype}")
    if kind == "i" and value.dtype.kind not in "iu":
        raise TypeError(f"{name} must be an integer array, not {value.dtype}")
    if kind == "f" and not np.isfinite(value).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return value


def _any_perpendicular(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row of ``n`` (unit vectors)."""
    axis = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t = axis - np.sum(axis * n, axis=1, keepdims=True) * n
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def compute_tangents(positions, normals, uvs, triangles) -> np.ndarray:
    """Per-vertex tangents (x, y, z, handedness) from a mesh's positions, normals and UVs.

    For each triangle with edges ``e1 = p1 - p0``, ``e2 = p2 - p0`` and UV differences
    ``(du1, dv1)``, ``(du2, dv2)``, solves ``e1 = du1*T + dv1*B`` and ``e2 = du2*T + dv2*B`` for
    T = dP/du and B = dP/dv, and adds both to the triangle's three vertices (triangles whose UVs
    have no area are skipped). Each vertex's sum T is then made orthogonal to its normal N
    (Gram-Schmidt: ``T = normalize(T - dot(T, N) N)``) and its handedness is
    ``w = sign(dot(cross(N, T), B))``: +1 for ordinary UVs, -1 where the UVs are mirrored.
    A vertex that no triangle gives a usable T gets an arbitrary unit vector perpendicular to N
    and w = +1.

    Parameters
    ----------
    positions, normals : ndarray
        (N, 3) vertex positions and normals (normals need not be unit length; not zero).
    uvs : ndarray
        (N, 2) texture coordinates (u along image columns, v up the image).
    triangles : ndarray
        (M, 3) integer vertex indices.

    Returns
    -------
    ndarray
        float32 (N, 4): unit tangent xyz orthogonal to the normal, and w = +1.0 or -1.0.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    >>> n = np.tile(np.float32([0, 0, 1]), (3, 1))
    >>> uv = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    >>> heightnorm.compute_tangents(p, n, uv, np.array([[0, 1, 2]]))[0]
    array([1., 0., 0., 1.], dtype=float32)
    >>> mirrored = uv * np.float32([-1, 1])  # u runs right to left
    >>> heightnorm.compute_tangents(p, n, mirrored, np.array([[0, 1, 2]]))[0]
    array([-1.,  0.,  0., -1.], dtype=float32)
    """
    positions = _check_array("positions", positions, 3, "f").astype(np.float64)
    normals = _check_array("normals", normals, 3, "f").astype(np.float64)
    uvs = _check_array("uvs", uvs, 2, "f").astype(np.float64)
    triangles = _check_array("triangles", triangles, 3, "i")
    count = positions.shape[0]
    if normals.shape[0] != count or uvs.shape[0] != count:
        raise ValueError(f"positions, normals and uvs must have the same length, not "
                         f"{count}, {normals.shape[0]} and {uvs.shape[0]}")
    if triangles.size and (triangles.min() < 0 or triangles.max() >= count):
        raise ValueError(f"triangles must index vertices 0..{count - 1}")
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(length == 0):
        raise ValueError("normals contains zero vectors")
    normals = normals / length
    tri = triangles.astype(np.int64)
    p0, p1, p2 = (positions[tri[:, k]] for k in range(3))
    t0, t1, t2 = (uvs[tri[:, k]] for k in range(3))
    e1, e2 = p1 - p0, p2 - p0
    du1, dv1 = (t1 - t0).T
    du2, dv2 = (t2 - t0).T
    det = du1 * dv2 - du2 * dv1
    ok = np.abs(det) > 1e-20
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    tan_u = (e1 * dv2[:, None] - e2 * dv1[:, None]) * inv  # dP/du
    tan_v = (e2 * du1[:, None] - e1 * du2[:, None]) * inv  # dP/dv
    t_sum = np.zeros((count, 3))
    b_sum = np.zeros((count, 3))
    for k in range(3):
        np.add.at(t_sum, tri[:, k], tan_u)
        np.add.at(b_sum, tri[:, k], tan_v)
    t = t_sum - np.sum(t_sum * normals, axis=1, keepdims=True) * normals
    t_len = np.linalg.norm(t, axis=1, keepdims=True)
    usable = t_len[:, 0] > 1e-9 * np.linalg.norm(t_sum, axis=1)
    usable &= t_len[:, 0] > 0
    t = np.where(usable[:, None], t / np.where(t_len > 0, t_len, 1.0), 0.0)
    if not usable.all():
        t[~usable] = _any_perpendicular(normals[~usable])
    w = np.where(np.sum(np.cross(normals, t) * b_sum, axis=1) < 0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1).astype(np.float32)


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
