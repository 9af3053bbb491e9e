"""Baking speed: heightnorm.bake against Blender's Cycles bake on the same meshes, same run.

The high poly is a displaced icosphere (20 * 4**SUBDIV triangles; 8 gives the issue's 1.31M),
the low poly a 32 x 16 UV sphere, both written as OBJ files. Timed, interleaved:

- heightnorm: ``bake()`` alone (BVH build + kernels + fill) on loaded meshes, and the whole
  process ``python -m heightnorm bake HIGH LOW -o OUT --size S --samples N`` (loading included);
- Blender (the ``bpy`` wheel, in its own venv: ``--bpy /work/bpyvenv/bin/python``; skipped when
  missing): ``bpy.ops.object.bake(type="NORMAL")`` alone, and the whole process with OBJ import,
  1 sample (Blender's extra AA samples jitter on the hit triangle and cast no new rays);
- embreex (Embree's Python binding, ``--embree-python`` of a venv that has it; optional):
  rays/s of the same nearest-hit queries as ``heightnorm.mesh.bvh.trace_rays``.

Prints rays/s and ratios. Say which CPU: the numbers are the machine's, at its current load.

    python benchmarks/bench_bake.py [--size 2048] [--samples 4] [--subdiv 8]
        [--bpy /work/bpyvenv/bin/python] [--embree-python /work/bpyvenv/bin/python]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

import heightnorm as hn  # noqa: E402
from heightnorm.mesh.bvh import build_bvh, trace_rays  # noqa: E402
from heightnorm.mesh.loading import TriangleMesh  # noqa: E402

EXTRUSION = 0.05
MAX_DISTANCE = 0.1


def displaced_icosphere(subdiv: int) -> TriangleMesh:
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=subdiv)
    v = np.asarray(ico.vertices)
    bump = 1 + 0.02 * np.sin(9 * v[:, 0]) * np.sin(11 * v[:, 1]) * np.sin(7 * v[:, 2] + 1)
    return TriangleMesh.from_arrays(v * bump[:, None], ico.faces)


def uv_sphere(rings=16, segments=32) -> TriangleMesh:
    from heightnorm.mesh.loading import split_quads
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    uv = np.stack([ph / (2 * np.pi), 1 - th / np.pi], -1).reshape(-1, 2)
    a = (np.arange(rings)[:, None] * (segments + 1) + np.arange(segments)).ravel()
    tris = split_quads(np.stack([a, a + segments + 1, a + segments + 2, a + 1], 1), uv, n)
    p = n[tris]
    keep = ~(np.all(p[:, 0] == p[:, 1], 1) | np.all(p[:, 1] == p[:, 2], 1)
             | np.all(p[:, 0] == p[:, 2], 1))
    return TriangleMesh.from_arrays(n, tris[keep], normals=n, uvs=uv)


def write_obj(path: Path, mesh: TriangleMesh) -> None:
    with open(path, "w") as f:
        np.savetxt(f, mesh.positions, fmt="v %.7g %.7g %.7g")
        if mesh.uvs is not None:
            np.savetxt(f, mesh.uvs, fmt="vt %.7g %.7g")
        np.savetxt(f, mesh.normals, fmt="vn %.6g %.6g %.6g")
        t = mesh.triangles + 1
        if mesh.uvs is not None:
            np.savetxt(f, np.repeat(t, 3, axis=1), fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
        else:
            np.savetxt(f, np.repeat(t, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")


BLENDER_SCRIPT = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import bpy
    high, low, size, samples, extrusion, distance, out = sys.argv[1:8]
    size, samples = int(size), int(samples)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=high)
    high_obj = bpy.context.selected_objects[0]
    bpy.ops.wm.obj_import(filepath=low)
    low_obj = bpy.context.selected_objects[0]
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    image = bpy.data.images.new("bake", size, size, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    mat = bpy.data.materials.new("m")
    mat.use_nodes = True
    node = mat.node_tree.nodes.new("ShaderNodeTexImage")
    node.image = image
    mat.node_tree.nodes.active = node
    node.select = True
    low_obj.data.materials.clear()
    low_obj.data.materials.append(mat)
    bpy.ops.object.select_all(action="DESELECT")
    high_obj.select_set(True)
    low_obj.select_set(True)
    bpy.context.view_layer.objects.active = low_obj
    t1 = time.perf_counter()
    bpy.ops.object.bake(type="NORMAL", use_selected_to_active=True,
                        cage_extrusion=float(extrusion), max_ray_distance=float(distance),
                        normal_space="TANGENT", margin=16)
    t2 = time.perf_counter()
    image.filepath_raw = out
    image.file_format = "PNG"
    image.save()
    print(json.dumps({"bake_s": t2 - t1, "setup_s": t1 - t0, "version": bpy.app.version_string}))
""")

EMBREE_SCRIPT = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    data = np.load(sys.argv[1])
    t0 = time.perf_counter()
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, data["vertices"].astype(np.float32))
    t1 = time.perf_counter()
    o, d = data["origins"].astype(np.float32), data["directions"].astype(np.float32)
    t2 = time.perf_counter()
    ids = scene.run(o, d, query="INTERSECT")
    t3 = time.perf_counter()
    print(json.dumps({"build_s": t1 - t0, "trace_s": t3 - t2, "hits": int((ids >= 0).sum())}))
""")


def agreement(ours_path: Path, blender_path: Path, coverage: np.ndarray) -> str:
    """How far apart the two maps (8-bit ours, 16-bit Blender's PNG) are, as angles, on the
    texels heightnorm covered."""
    def unit(path):
        image = hn.read_image(path)[..., :3]
        return image.astype(np.float64) / np.iinfo(image.dtype).max * 2 - 1
    ours, theirs = unit(ours_path), unit(blender_path)
    if theirs.shape != ours.shape:
        return f"maps: Blender's is {theirs.shape}, heightnorm's {ours.shape}"
    a, b = ours[coverage], theirs[coverage]
    cos = (a * b).sum(-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return (f"maps, heightnorm (nearest hit either side) against Blender (first hit from the "
            f"cage), {coverage.sum()} covered texels: angle median {np.median(angle):.2f}, "
            f"95th percentile {np.percentile(angle, 95):.2f}, 99th {np.percentile(angle, 99):.2f}"
            f" degrees (heightnorm's 8-bit rounding alone: up to ~0.4)")


def run_json(cmd: list[str]) -> tuple[dict, float]:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed:\n{done.stderr[-2000:]}")
    line = [s for s in done.stdout.splitlines() if s.startswith("{")][-1]
    return json.loads(line), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--subdiv", type=int, default=8)
    ap.add_argument("--bpy", default="/work/bpyvenv/bin/python",
                    help="a Python with the bpy wheel (skipped if missing)")
    ap.add_argument("--embree-python", default="/work/bpyvenv/bin/python",
                    help="a Python with embreex (skipped if it lacks it)")
    ap.add_argument("--rays", type=int, default=1_000_000, help="rays for the embreex check")
    args = ap.parse_args()
    cpu = platform.processor() or platform.machine()
    try:
        cpu = [ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
               if ln.startswith("model name")][0]
    except (OSError, IndexError):
        pass
    print(f"CPU: {cpu}, {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
    work = Path(tempfile.mkdtemp(prefix="bench_bake_"))
    high = displaced_icosphere(args.subdiv)
    low = uv_sphere()
    hp, lp = work / "high.obj", work / "low.obj"
    write_obj(hp, high)
    write_obj(lp, low)
    print(f"high: {high.triangle_count} triangles; low: {low.triangle_count}; "
          f"{args.size}^2 x {args.samples} samples")
    results = {}

    # heightnorm, bake() alone (after a small warm-up that builds the kernel)
    hn.bake(low, low, size=16)
    start = time.perf_counter()
    res = hn.bake(high, low, size=args.size, samples=args.samples, extrusion=EXTRUSION,
                  max_distance=MAX_DISTANCE)
    call = time.perf_counter() - start
    results["hn_call"] = call
    print(f"heightnorm bake(): {call:.2f} s (BVH build {res.bvh_seconds:.2f} s, kernels "
          f"{res.bake_seconds:.2f} s: {res.rays / res.bake_seconds / 1e6:.2f} Mrays/s), "
          f"{res.rays} rays, misses {res.misses}")

    # heightnorm, whole process
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "heightnorm", "bake", str(hp), str(lp), "-o",
                    str(work / "hn.png"), "--size", str(args.size), "--samples",
                    str(args.samples), "--extrusion", str(EXTRUSION), "--max-distance",
                    str(MAX_DISTANCE), "-q", "--overwrite"], check=True, env=env)
    results["hn_process"] = time.perf_counter() - start
    print(f"heightnorm bake (process): {results['hn_process']:.2f} s")

    if Path(args.bpy).exists():
        try:
            script = work / "blender_bake.py"
            script.write_text(BLENDER_SCRIPT)
            info, wall = run_json([args.bpy, str(script), str(hp), str(lp), str(args.size), "1",
                                   str(EXTRUSION), str(MAX_DISTANCE), str(work / "bl.png")])
            results["bl_call"], results["bl_process"] = info["bake_s"], wall
            print(f"Blender {info['version']} Cycles bake, 1 sample: bake call "
                  f"{info['bake_s']:.2f} s, process {wall:.2f} s")
            print(f"ratios (Blender 1 sample / heightnorm {args.samples} samples): bake call "
                  f"{results['bl_call'] / results['hn_call']:.2f}x, process "
                  f"{results['bl_process'] / results['hn_process']:.2f}x (>1: heightnorm "
                  f"faster)")
            print(agreement(work / "hn.png", work / "bl.png", res.coverage))
        except (RuntimeError, OSError) as exc:
            print(f"Blender: skipped ({exc})")
    else:
        print(f"Blender: skipped ({args.bpy} not found)")

    # ray throughput against embreex on the same queries
    rng = np.random.default_rng(0)
    d = rng.standard_normal((args.rays, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origins, directions = 1.3 * d, -d
    start = time.perf_counter()
    bvh = build_bvh(high.positions, high.triangles)
    build = time.perf_counter() - start
    trace_rays(bvh, origins[:64], directions[:64])
    start = time.perf_counter()
    _, tri, _ = trace_rays(bvh, origins, directions)
    ours = time.perf_counter() - start
    print(f"BVH: build {build:.2f} s ({bvh.node_count} nodes, depth {bvh.depth}); trace "
          f"{args.rays / ours / 1e6:.2f} Mrays/s ({(tri >= 0).mean():.3f} hit)")
    if Path(args.embree_python).exists():
        npz = work / "rays.npz"
        np.savez(npz, vertices=high.positions[high.triangles], origins=origins,
                 directions=directions)
        script = work / "embree_rays.py"
        script.write_text(EMBREE_SCRIPT)
        try:
            info, _ = run_json([args.embree_python, str(script), str(npz)])
            print(f"embreex: build {info['build_s']:.2f} s, trace "
                  f"{args.rays / info['trace_s'] / 1e6:.2f} Mrays/s; ratio embreex / "
                  f"heightnorm rays/s {ours / info['trace_s']:.2f}x")
        except (RuntimeError, OSError) as exc:
            print(f"embreex: skipped ({str(exc).splitlines()[-1]})")


if __name__ == "__main__":
    main()
