"""Lighting-preview kernel time against a numpy (float64) shading of the same quad.

Renders examples/gravel.png's normal map (albedo: the image itself) at SIZE x SIZE (default
1024) on the sphere, the quad and the cube, timing the preview kernel alone with OpenCL
profiling events (median of RUNS after a warm-up), plus the one-off texture preparation and a
whole render_preview() call. The baseline is tests/preview_reference.quad_shading, a vectorised
numpy shading of the camera-facing quad (no mesh), timed in the same run; the ratio is
numpy time / kernel time for the quad. With --mesh-subdiv N, also the preview on a user's mesh
(``render_preview(mesh=...)``): a displaced icosphere of 20 * 4^N triangles (8: 1.31M) with
spherical UVs, its preparation (MikkTSpace tangents, the hierarchy) and its kernel time against
the built-in sphere's in the same run.

    python benchmarks/bench_preview.py [--size 1024] [--runs 9] [--device SPEC] [--mesh-subdiv 8]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

import preview_reference  # noqa: E402

import heightnorm as hn  # noqa: E402
from heightnorm.cl.runtime import get_runtime  # noqa: E402
from heightnorm.preview import render as pv  # noqa: E402


def kernel_ms(scene, out, runs: int) -> list[float]:
    light = scene.settings.light
    scene.enqueue(out, light=light)[1][0].wait()  # warm-up (builds the work-group function)
    times = []
    for _ in range(runs):
        event = scene.enqueue(out, light=light)[1][0]
        event.wait()
        times.append((event.profile.end - event.profile.start) * 1e-6)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--device", default=None)
    ap.add_argument("--mesh-subdiv", type=int, default=0, metavar="N",
                    help="also preview a 20 * 4^N-triangle icosphere mesh (0: no mesh)")
    args = ap.parse_args()
    runs = max(args.runs, 7)
    rt = get_runtime(args.device)
    print(f"device: {rt.device.name.strip()} ({rt.device.platform.name.strip()})")
    image = hn.read_image(os.path.join(HERE, "..", "examples", "gravel.png"))
    packed = hn.normal_map(image, device=args.device)
    size = (args.size, args.size)
    npix = args.size * args.size
    print(f"{args.size}x{args.size} preview of a {packed.shape[1]}x{packed.shape[0]} map with "
          f"albedo; kernel time, median of {runs}")
    results = {}
    for shape, options in (("sphere", {}), ("quad", {}), ("cube", dict(yaw=35, pitch=25))):
        settings, normal, tex, mesh = pv._prepare(packed, image, True, "unit",
                                                  dict(shape=shape, size=size, **options))
        t = time.perf_counter()
        scene = pv._Scene(rt, settings, normal, tex, True, mesh)
        for event in scene.events:
            event.wait()
        prep = [(e.profile.end - e.profile.start) * 1e-6 for e in scene.events]
        out = np.empty((args.size, args.size, 3), np.uint8)
        ms = statistics.median(kernel_ms(scene, out, runs))
        results[shape] = ms
        t = time.perf_counter()
        hn.render_preview(packed, albedo=image, shape=shape, size=size, device=args.device,
                          **options)
        whole = (time.perf_counter() - t) * 1e3
        print(f"  {shape:<6} kernel {ms:7.2f} ms  {npix / ms / 1e3:7.1f} Mpix/s   "
              f"(texture preparation {sum(prep):.2f} ms; render_preview() {whole:.1f} ms)")
    t = time.perf_counter()
    for _ in range(3):
        preview_reference.quad_shading(packed, albedo=image, size=size)
    numpy_ms = (time.perf_counter() - t) / 3 * 1e3
    print(f"  numpy float64 quad shading (baseline) {numpy_ms:.0f} ms  "
          f"{npix / numpy_ms / 1e3:.1f} Mpix/s")
    print(f"  ratio numpy / kernel for the quad: {numpy_ms / results['quad']:.0f}x")
    if args.mesh_subdiv:
        mesh_preview(args, rt, packed, image, runs, results["sphere"])


def mesh_preview(args, rt, packed, image, runs: int, sphere_ms: float) -> None:
    """The preview on a displaced icosphere with spherical UVs, kernel time and preparation."""
    import trimesh

    from heightnorm.mesh.loading import TriangleMesh
    from heightnorm.preview import mesh as pm
    ico = trimesh.creation.icosphere(subdivisions=args.mesh_subdiv)
    v = np.asarray(ico.vertices)
    v = v * (1 + 0.02 * np.sin(9 * v[:, 0]) * np.sin(11 * v[:, 1]))[:, None]
    uv = np.stack([np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi) + 0.5,
                   np.arccos(np.clip(v[:, 2] / np.linalg.norm(v, axis=1), -1, 1)) / np.pi], 1)
    mesh = TriangleMesh.from_arrays(v, ico.faces, uvs=uv)
    size = (args.size, args.size)
    t = time.perf_counter()
    preview, bvh = pm._preview_mesh(mesh, args.device)
    prepare = time.perf_counter() - t
    settings, normal, tex, _ = pv._prepare(packed, image, True, "unit",
                                           dict(shape="quad", size=size))
    scene = pm._MeshScene(rt, settings, normal, tex, True, preview, bvh)
    out = np.empty((args.size, args.size, 3), np.uint8)
    ms = statistics.median(kernel_ms(scene, out, runs))
    print(f"  mesh ({mesh.triangle_count} triangles) kernel {ms:7.2f} ms "
          f"({ms / sphere_ms:.1f}x the built-in sphere's); preparing it {prepare:.2f} s "
          f"(hierarchy {bvh.build_seconds:.2f} s, the rest MikkTSpace tangents)")


if __name__ == "__main__":
    main()
