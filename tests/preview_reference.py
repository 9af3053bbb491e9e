"""Float64 numpy reference of the lighting preview (test oracle for kernels/preview/preview.cl).

Written from the documented model, not from the kernel: rays from the eye through pixel centres,
brute-force intersection with every triangle of the mesh, barycentric interpolation of the
vertex data, the tangent frame, bilinear wrapping texture lookups, and the shading formula.
"""

from __future__ import annotations

import math

import numpy as np

EYE_DISTANCE = 5.0  # documented camera: eye on +z at this distance
FILL = 0.9  # the shape's frame radius fills this fraction of half the smaller side


def rotation(axis, degrees) -> np.ndarray:
    """Right-handed rotation about a unit axis (Rodrigues)."""
    k = np.asarray(axis, np.float64)
    a = math.radians(degrees)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * kx @ kx


def world_matrix(yaw=0.0, pitch=0.0, roll=0.0) -> np.ndarray:
    """Yaw about +y, then pitch about +x, then roll about +z."""
    return rotation((0, 0, 1), roll) @ rotation((1, 0, 0), pitch) @ rotation((0, 1, 0), yaw)


def camera_rays(width, height, frame_radius):
    """Eye position and unit ray directions (H, W, 3) through the pixel centres."""
    r = frame_radius
    tan_half = r / math.sqrt(EYE_DISTANCE**2 - r * r) / FILL
    m = min(width, height)
    x = (2 * (np.arange(width) + 0.5) - width) / m * tan_half
    y = (height - 2 * (np.arange(height) + 0.5)) / m * tan_half
    d = np.stack(np.broadcast_arrays(x[None, :], y[:, None], -1.0), axis=-1).astype(np.float64)
    return np.array([0.0, 0.0, EYE_DISTANCE]), d / np.linalg.norm(d, axis=-1, keepdims=True)


def intersect(positions, triangles, origin, dirs, chunk=256):
    """Nearest front-face hit of each ray (N, 3) from ``origin``: (hit, triangle, b1, b2)."""
    p = np.asarray(positions, np.float64)
    tri = np.asarray(triangles)
    n = dirs.shape[0]
    best = np.full(n, np.inf)
    index = np.zeros(n, np.int64)
    b1 = np.zeros(n)
    b2 = np.zeros(n)
    for start in range(0, len(tri), chunk):
        t3 = tri[start:start + chunk]
        p0, p1, p2 = p[t3[:, 0]], p[t3[:, 1]], p[t3[:, 2]]
        e1, e2 = p1 - p0, p2 - p0  # (T, 3)
        pv = np.cross(dirs[:, None, :], e2[None])  # (N, T, 3)
        det = np.einsum("tk,ntk->nt", e1, pv)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = origin[None, :] - p0  # (T, 3)
            u = np.einsum("tk,ntk->nt", tv, pv) * inv
            qv = np.cross(tv, e1)  # (T, 3)
            v = dirs @ qv.T * inv
            t = (e2 * qv).sum(axis=1)[None, :] * inv
        ok = (det > 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        t = np.where(ok, t, np.inf)
        k = np.argmin(t, axis=1)
        tk = t[np.arange(n), k]
        better = tk < best
        best = np.where(better, tk, best)
        index = np.where(better, start + k, index)
        b1 = np.where(better, u[np.arange(n), k], b1)
        b2 = np.where(better, v[np.arange(n), k], b2)
    return np.isfinite(best), index, b1, b2


def sample_wrap(tex, u, v):
    """Bilinear, wrapping lookup of an (h, w, c) texture; v = 1 is the top edge of row 0."""
    h, w = tex.shape[:2]
    x = (u - np.floor(u)) * w - 0.5
    y = (1 - (v - np.floor(v))) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    c00 = tex[y0 % h, x0 % w]
    c01 = tex[y0 % h, (x0 + 1) % w]
    c10 = tex[(y0 + 1) % h, x0 % w]
    c11 = tex[(y0 + 1) % h, (x0 + 1) % w]
    return (c00 * (1 - fx) * (1 - fy) + c01 * fx * (1 - fy) + c10 * (1 - fx) * fy
            + c11 * fx * fy)


def srgb_decode(c):
    c = np.clip(np.asarray(c, np.float64), 0, 1)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def srgb_encode(c):
    c = np.clip(np.asarray(c, np.float64), 0, 1)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def normal_vectors(normal_map, float_encoding="unit"):
    """An (h, w, 3) float64 field whose normalised bilinear blend is the map's normal."""
    m = np.asarray(normal_map)
    if m.dtype == np.uint8:
        p = m.astype(np.float64) / 255
    elif m.dtype == np.uint16:
        p = m.astype(np.float64) / 65535
    else:
        p = m.astype(np.float64)
        if float_encoding == "unit":
            p = (p + 1) / 2
    n = 2 * p - 1
    if n.shape[2] == 2:
        z = np.sqrt(np.clip(1 - n[..., 0] ** 2 - n[..., 1] ** 2, 0, None))
        n = np.concatenate([n, z[..., None]], axis=2)
    return n[..., :3]


def _unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _blinn_phong(nw, dirs, light, ambient, specular, shininess):
    """Diffuse factor (ambient + Lambert) and Blinn-Phong highlight per ray."""
    light = np.asarray(light, np.float64) / np.linalg.norm(light)
    half = _unit(light[None, :] - dirs)
    ndl = nw @ light
    ndh = np.maximum((nw * half).sum(axis=1), 0)
    diffuse = ambient + (1 - ambient) * np.maximum(ndl, 0)
    spec = np.where(ndl > 0, specular * ndh**shininess, 0.0)
    return diffuse, spec


def _image(colour, diffuse, spec, hit, background, width, height):
    """The lit colour as 8-bit sRGB where rays hit, the background elsewhere; and the hits."""
    rgb = colour * diffuse[:, None] + spec[:, None]
    out = np.floor(srgb_encode(rgb) * 255 + 0.5)
    out = np.where(hit[:, None], out, np.asarray(background, np.float64)[None, :])
    return out.reshape(height, width, 3).astype(np.uint8), hit.reshape(height, width)


def render(mesh, normal_map=None, *, albedo=None, light=(-0.5, 0.5, 1.0), yaw=0.0, pitch=0.0,
           roll=0.0, size=(64, 64), convention="opengl", strength=1.0, ambient=0.08,
           specular=0.2, shininess=40.0, background=(38, 40, 44), float_encoding="unit",
           albedo_srgb=True):
    """The preview image, uint8 (H, W, 3), and the hit mask (H, W)."""
    width, height = size
    world = world_matrix(yaw, pitch, roll)
    inverse = np.linalg.inv(world)
    eye, dirs = camera_rays(width, height, mesh.frame_radius)
    dirs = dirs.reshape(-1, 3)
    hit, tri, b1, b2 = intersect(mesh.positions, mesh.triangles, inverse @ eye,
                                 dirs @ inverse.T)
    vid = np.asarray(mesh.triangles, np.int64)[tri]
    weights = np.stack([1 - b1 - b2, b1, b2], axis=1)[:, :, None]

    def blend(attr):
        return (np.asarray(attr, np.float64)[vid] * weights).sum(axis=1)

    n = _unit(blend(mesh.normals) @ inverse)  # inverse-transpose applied to column vectors
    tw = blend(mesh.tangents)
    t = tw[:, :3] @ world.T
    t = _unit(t - (t * n).sum(axis=1, keepdims=True) * n)
    b = np.where(tw[:, 3:] < 0, -1.0, 1.0) * np.cross(n, t)
    uv = blend(mesh.uvs)
    if normal_map is None:
        m = np.tile([0.0, 0.0, 1.0], (len(dirs), 1))
    else:
        m = _unit(sample_wrap(normal_vectors(normal_map, float_encoding), uv[:, 0], uv[:, 1]))
        if convention == "directx":
            m[:, 1] *= -1
        m[:, :2] *= strength
        m = _unit(m)
    nw = _unit(t * m[:, :1] + b * m[:, 1:2] + n * m[:, 2:])
    diffuse, spec = _blinn_phong(nw, dirs, light, ambient, specular, shininess)
    if albedo is None:
        colour = np.ones((len(dirs), 3))
    else:
        a = np.asarray(albedo)
        a = a[:, :, None] if a.ndim == 2 else a
        scale = {np.uint8: 255.0, np.uint16: 65535.0}.get(a.dtype.type, 1.0)
        a = a.astype(np.float64) / scale
        a = a[..., :1] if a.shape[2] < 3 else a[..., :3]
        a = np.repeat(a, 3 // a.shape[2], axis=2)
        colour = sample_wrap(srgb_decode(a) if albedo_srgb else a, uv[:, 0], uv[:, 1])
    return _image(colour, diffuse, spec, hit, background, width, height)


def quad_shading(normal_map, *, albedo=None, light=(-0.5, 0.5, 1.0), size=(64, 64),
                 convention="opengl", strength=1.0, ambient=0.08, specular=0.2,
                 shininess=40.0, background=(38, 40, 44), float_encoding="unit"):
    """Analytic reference for the camera-facing quad (no mesh): the plane z = 0 with
    half-extents from the map's aspect, T = +x, B = +y, N = +z, UVs affine in x and y."""
    width, height = size
    mh, mw = np.asarray(normal_map).shape[:2]
    aspect = mw / mh
    hx, hy = (1.0, 1.0 / aspect) if aspect >= 1 else (aspect, 1.0)
    eye, dirs = camera_rays(width, height, 1.0)
    dirs = dirs.reshape(-1, 3)
    t = eye[2] / -dirs[:, 2]
    x, y = dirs[:, 0] * t, dirs[:, 1] * t
    hit = (np.abs(x) <= hx) & (np.abs(y) <= hy)
    u, v = (x + hx) / (2 * hx), (y + hy) / (2 * hy)
    m = _unit(sample_wrap(normal_vectors(normal_map, float_encoding), u, v))
    if convention == "directx":
        m[:, 1] *= -1
    m[:, :2] *= strength
    nw = _unit(m)  # T, B, N are the world axes
    diffuse, spec = _blinn_phong(nw, dirs, light, ambient, specular, shininess)
    if albedo is None:
        colour = np.ones((len(dirs), 3))
    else:
        a = np.asarray(albedo).astype(np.float64) / 255
        a = a[:, :, None] if a.ndim == 2 else a
        a = np.repeat(a[..., :3], 3 // min(a.shape[2], 3), axis=2)
        colour = sample_wrap(srgb_decode(a), u, v)
    return _image(colour, diffuse, spec, hit, background, width, height)
