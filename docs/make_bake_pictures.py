"""Render the README's bake picture into docs/bake_sphere.png.

    python docs/make_bake_pictures.py

A "sculpt" (a bumpy icosphere, 82k triangles, no UVs) is baked into a 16 x 32 UV sphere
(992 triangles) at 512 x 512 with 4 samples; three previews side by side, 4-pixel white gaps:
the high poly itself, the low poly with its own normals, and the low poly with the baked map
(decoded in its MikkTSpace frame). The baked map itself is docs/bake_sphere_normal.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "benchmarks"))

from bench_bake import uv_sphere  # noqa: E402

import heightnorm as hn  # noqa: E402
from heightnorm.mesh.loading import TriangleMesh  # noqa: E402

GAP = 4


def sculpt() -> TriangleMesh:
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=6)
    v = np.asarray(ico.vertices)
    bump = 1 + 0.04 * np.sin(9 * v[:, 0]) * np.sin(11 * v[:, 1]) * np.sin(7 * v[:, 2] + 1) \
        + 0.015 * np.sin(31 * v[:, 0] + 2 * v[:, 2]) * np.cos(27 * v[:, 1])
    p = v * bump[:, None]
    return TriangleMesh.from_arrays(p, ico.faces, uvs=np.zeros((len(p), 2)))


def main() -> None:
    high = sculpt()
    low = uv_sphere()
    result = hn.bake(high, low, size=512, samples=4, extrusion=0.08, max_distance=0.16)
    print(f"misses {result.misses}, {result.rays} rays, BVH {result.bvh_seconds:.2f} s, "
          f"kernels {result.bake_seconds:.2f} s")
    hn.write_image(HERE / "bake_sphere_normal.png", result.packed_normal()[::2, ::2].copy(),
                   overwrite=True)
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    kw = dict(size=(256, 256), yaw=25, pitch=15, light=(-0.6, 0.5, 1))
    tiles = [hn.render_preview(flat, mesh=high, **kw), hn.render_preview(flat, mesh=low, **kw),
             hn.render_preview(result.normal, mesh=low, **kw)]
    gap = np.full((256, GAP, 3), 255, np.uint8)
    picture = np.concatenate([tiles[0], gap, tiles[1], gap, tiles[2]], axis=1)
    hn.write_image(HERE / "bake_sphere.png", picture, srgb=True, overwrite=True)


if __name__ == "__main__":
    main()
