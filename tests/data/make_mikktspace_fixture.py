"""Make ``mikktspace_blender.npz``: Blender's MikkTSpace tangents on small test meshes.

Run once with the ``bpy`` wheel in a separate venv (never a heightnorm dependency):
``python3 -m venv /work/bpyvenv && /work/bpyvenv/bin/pip install bpy`` then
``/work/bpyvenv/bin/python tests/data/make_mikktspace_fixture.py``. Per mesh the file holds the
per-loop positions, corner normals, UVs, tangents and signs, and each polygon's loop start and
size, which ``tests/test_mikktspace.py`` feeds to ``heightnorm.mikktspace_tangents``.
"""

import math
from pathlib import Path

import bpy
import numpy as np


def uv_sphere(rings=6, segments=8):
    verts, faces, uvs = [], [], []
    for r in range(rings + 1):
        theta = math.pi * r / rings
        for s in range(segments + 1):
            phi = 2 * math.pi * s / segments
            verts.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                          math.cos(theta)))
    # shared positions: weld the seam column and the poles in position, keep UVs per loop
    index = {}
    pos = []
    for v in verts:
        key = tuple(round(c, 6) for c in v)
        if key not in index:
            index[key] = len(pos)
            pos.append(v)
    vid = [index[tuple(round(c, 6) for c in v)] for v in verts]
    for r in range(rings):
        for s in range(segments):
            a, b = r * (segments + 1) + s, r * (segments + 1) + s + 1
            c, d = a + segments + 1, b + segments + 1
            quad = [a, c, d, b]
            uv = [(s / segments, 1 - r / rings), (s / segments, 1 - (r + 1) / rings),
                  ((s + 1) / segments, 1 - (r + 1) / rings), ((s + 1) / segments, 1 - r / rings)]
            ids = [vid[k] for k in quad]
            keep = [k for k in range(4) if ids[k] not in ids[:k]]  # poles: triangles
            faces.append([ids[k] for k in keep])
            uvs.append([uv[k] for k in keep])
    return pos, faces, uvs


def mirrored_grid(n=4):
    """A bumpy grid whose left half has mirrored U (a mirror seam down the middle), quads."""
    pos, faces, uvs = [], [], []
    for j in range(n + 1):
        for i in range(n + 1):
            x, y = i / n * 2 - 1, j / n * 2 - 1
            pos.append((x, y, 0.2 * math.sin(2.1 * x + 0.7) * math.cos(1.3 * y)))
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            quad = [a, a + 1, a + n + 2, a + n + 1]
            uv = []
            for k in quad:
                x, y = pos[k][0], pos[k][1]
                uv.append((abs(x) * 0.9 + 0.05 + 0.03 * y * y, (y + 1) / 2))
            faces.append(quad)
            uvs.append(uv)
    return pos, faces, uvs


def stretched_quads(n=3):
    """Irregular quads with sheared, stretched UVs (the split diagonal matters)."""
    rng = np.random.default_rng(3)
    pos, faces, uvs = [], [], []
    for j in range(n + 1):
        for i in range(n + 1):
            pos.append((i + 0.3 * rng.standard_normal(), j + 0.3 * rng.standard_normal(),
                        0.4 * rng.standard_normal()))
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            quad = [a, a + 1, a + n + 2, a + n + 1]
            faces.append(quad)
            uvs.append([(pos[k][0] * 0.2 + pos[k][1] * 0.05 + 0.1 * rng.random(),
                         pos[k][1] * 0.35) for k in quad])
    return pos, faces, uvs


def with_degenerate():
    """A fan of triangles with a zero-area sliver (two corners at one position)."""
    pos = [(0, 0, 0), (1, 0, 0.1), (1, 1, 0), (0, 1, 0.2), (-1, 0.5, 0), (0.5, -1, 0.1),
           (1, 0, 0.1)]  # 6 is at 1's position
    faces = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 5, 1], [1, 6, 2]]
    uvs = [[(0.5, 0.5), (1, 0.5), (1, 1)], [(0.5, 0.5), (1, 1), (0.5, 1)],
           [(0.5, 0.5), (0.5, 1), (0, 0.75)], [(0.5, 0.5), (0.75, 0), (1, 0.5)],
           [(1, 0.5), (1, 0.5), (1, 1)]]
    return pos, faces, uvs


def build(name, pos, faces, uvs, smooth=True):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(pos, [], faces)
    mesh.update()
    layer = mesh.uv_layers.new(name="UVMap")

    for poly, face_uv in zip(mesh.polygons, uvs, strict=True):
        for li, uv in zip(poly.loop_indices, face_uv, strict=True):
            layer.data[li].uv = uv
        poly.use_smooth = smooth

    mesh.update()
    mesh.calc_tangents(uvmap="UVMap")
    layer = mesh.uv_layers["UVMap"]  # the old reference dangles after calc_tangents
    n_loops = len(mesh.loops)
    out = {
        "positions": np.array([mesh.vertices[lp.vertex_index].co[:] for lp in mesh.loops],
                              np.float32),
        "normals": np.array([mesh.corner_normals[i].vector[:] for i in range(n_loops)],
                            np.float32),
        "uvs": np.array([layer.data[i].uv[:] for i in range(n_loops)], np.float32),
        "tangents": np.array([lp.tangent[:] for lp in mesh.loops], np.float32),
        "signs": np.array([lp.bitangent_sign for lp in mesh.loops], np.float32),
        "loop_start": np.array([p.loop_start for p in mesh.polygons], np.int32),
        "loop_total": np.array([p.loop_total for p in mesh.polygons], np.int32),
    }
    return {f"{name}/{k}": v for k, v in out.items()}


if __name__ == "__main__":
    arrays = {}
    arrays.update(build("sphere", *uv_sphere()))
    arrays.update(build("mirrored", *mirrored_grid()))
    arrays.update(build("stretched", *stretched_quads()))
    arrays.update(build("hard_stretched", *stretched_quads(), smooth=False))
    arrays.update(build("degenerate", *with_degenerate()))
    arrays["blender_version"] = np.array(bpy.app.version_string)
    np.savez_compressed(Path(__file__).with_name("mikktspace_blender.npz"), **arrays)
    print("wrote", len(arrays), "arrays, Blender", bpy.app.version_string)
