"""Per-vertex tangents of a triangle mesh (the frame a tangent-space normal map is read in).

The conventions are those of :mod:`heightnorm.mesh.primitives`: UV ``v`` runs up the image, and a
tangent is (x, y, z, w), a unit vector along dP/du orthogonal to the vertex normal with the
handedness ``w`` = +1 or -1 such that ``B = w * cross(N, T)`` points along dP/dv. Other tangent
generators (MikkTSpace, which bakers use) belong here as functions of their own.
"""

from __future__ import annotations

import numpy as np

__all__ = ["compute_tangents"]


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
