"""``heightnorm bake HIGH LOW -o OUT.png``: bake a high-poly mesh into a low poly's UV layout."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..mesh.loading import QUAD_SPLITS
from .common import device_parent, overwrite_parent, quiet_parent

DEFAULT_SIZE = 2048


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number, not {text!r}")
    return value


def _int_range(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be an integer {low}-{high}, not {text!r}")
        return value
    return parse


def _size(text: str):
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(1 <= v <= 16384 for v in values):
        raise argparse.ArgumentTypeError(f"must be N or WxH (1-16384), not {text!r}")
    return values[0] if len(values) == 1 else tuple(values)


def _maps(text: str) -> tuple[str, ...]:
    from ..bake import BAKE_MAPS
    names = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in names if m not in BAKE_MAPS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"must be a comma list of {', '.join(BAKE_MAPS)}, "
                                         f"not {text!r}")
    return names if "normal" in names else ("normal",) + names


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "bake", parents=[device_parent(), overwrite_parent(), quiet_parent()],
        help="bake a high-poly mesh's normals (height, AO) into a low poly's UV layout",
        description="Bake the detail of HIGH into the UV layout of LOW: for every texel of "
                    "LOW's UVs a ray from LOW's surface (pushed out along its smooth normal, "
                    "or from a cage) finds HIGH, and HIGH's normal is written in LOW's "
                    "MikkTSpace tangent frame (as Blender, Unity, Unreal and glTF render "
                    "it). OUT is the normal map; other maps go beside it as "
                    "<stem>_height.png and <stem>_ao.png. Meshes: OBJ, PLY, glTF/GLB, STL "
                    "(HIGH only; it needs no UVs).")
    p.add_argument("high", metavar="HIGH", help="the detailed mesh")
    p.add_argument("low", metavar="LOW", help="the mesh with the UV layout")
    p.add_argument("-o", "--output", metavar="OUT.png", required=True,
                   help="the normal map to write (8 or 16-bit PNG, TIFF, ...)")
    p.add_argument("--size", type=_size, default=DEFAULT_SIZE, metavar="N|WxH",
                   help="map size in texels (default: %(default)s)")
    p.add_argument("--extrusion", type=_positive_float, metavar="E",
                   help="how far in front of LOW's surface rays start, in the meshes' units "
                        "(default: 2%% of LOW's bounding-box diagonal; ignored with --cage)")
    p.add_argument("--max-distance", type=_positive_float, metavar="D",
                   help="how far rays search from their start, through LOW's surface and "
                        "behind it (default: twice the extrusion, or the cage distance)")
    p.add_argument("--cage", metavar="CAGE",
                   help="a pushed-out copy of LOW (same triangles); rays go from it to LOW")
    p.add_argument("--forward-only", action="store_true",
                   help="take the first hit coming from the cage, as Blender does (default: "
                        "the hit nearest LOW's surface, in front or behind)")
    p.add_argument("--samples", type=_int_range(1, 64), default=1, metavar="N",
                   help="rays per texel, averaged (default: %(default)s)")
    p.add_argument("--margin", type=_int_range(0, 4096), default=16, metavar="PX",
                   help="texels each UV chart grows by (default: %(default)s)")
    p.add_argument("--directx", dest="convention", action="store_const", const="directx",
                   default="opengl", help="DirectX (Y-) normal map (default: OpenGL, Y+)")
    p.add_argument("--bits", type=int, choices=(8, 16), default=8,
                   help="bits per channel of the maps (default: %(default)s)")
    p.add_argument("--maps", type=_maps, default=("normal",), metavar="LIST",
                   help="maps to make: normal,height,ao (default: normal)")
    p.add_argument("--ao-rays", type=_int_range(1, 1024), default=16, metavar="N",
                   help="ambient-occlusion rays per sample (default: %(default)s)")
    p.add_argument("--quads", choices=QUAD_SPLITS, default="fixed",
                   help="how OBJ quads of the low poly (and cage) become triangles: 'fixed' "
                        "along their 0-2 diagonal, as Blender bakes and renders them "
                        "(default), or 'mikktspace' along MikkTSpace's shorter UV diagonal, for "
                        "renderers that split them so; the tangents are MikkTSpace's either way")
    p.add_argument("--miss-mask", metavar="FILE",
                   help="also write a mask of the texels whose rays all missed (white)")


def _progress_bar(quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm
    bar = tqdm(total=1, unit="texel", unit_scale=True, file=sys.stderr, dynamic_ncols=True,
               desc="bake")

    def update(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()
    return bar, update


def run(args) -> int:
    import numpy as np

    from ..bake import bake
    from ..batch.files import check_output_path
    from ..formats.images import write_image
    from ..mesh.loading import MESH_FORMATS, load_mesh

    output = Path(args.output)
    inputs = [Path(args.high), Path(args.low)] + ([Path(args.cage)] if args.cage else [])
    for path in inputs:
        if path.suffix.lower() not in MESH_FORMATS:
            raise ValueError(f"{path}: unknown mesh format {path.suffix!r}; accepted: "
                             f"{', '.join(MESH_FORMATS)}")
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file")
    targets = {"normal": output}
    for name in args.maps:
        if name != "normal":
            targets[name] = output.with_name(f"{output.stem}_{name}{output.suffix}")
    if args.miss_mask:
        targets["miss"] = Path(args.miss_mask)
    if len({t.resolve() for t in targets.values()}) != len(targets):
        raise ValueError(f"{output}: two outputs would be the same file")
    for target in targets.values():
        for path in inputs:
            check_output_path(path, target, overwrite=args.overwrite)
    low = load_mesh(args.low, quads=args.quads)
    if low.uvs is None:
        raise ValueError(f"{args.low}: has no UVs to bake into")
    high = load_mesh(args.high)
    cage = load_mesh(args.cage, quads=args.quads) if args.cage else None
    bar, update = _progress_bar(args.quiet)
    try:
        result = bake(high, low, size=args.size, extrusion=args.extrusion,
                      max_distance=args.max_distance, cage=cage, forward_only=args.forward_only,
                      samples=args.samples, margin=args.margin, convention=args.convention,
                      maps=args.maps, ao_rays=args.ao_rays, device=args.device,
                      progress=update)
    finally:
        if bar is not None:
            bar.close()
    write_image(targets["normal"], result.packed_normal(args.bits), overwrite=args.overwrite)
    scale = 1.0
    if result.height is not None:
        covered = result.height[result.coverage]
        scale = float(np.abs(covered).max()) if covered.size else 0.0
        scale = scale if scale > 0 else 1.0
        h01 = 0.5 + result.height / (2 * scale)
        write_image(targets["height"], _quantise(h01, args.bits), overwrite=args.overwrite)
    if result.ao is not None:
        write_image(targets["ao"], _quantise(result.ao, args.bits), overwrite=args.overwrite)
    if args.miss_mask:
        write_image(targets["miss"], result.miss_mask.astype(np.uint8) * np.uint8(255),
                    overwrite=args.overwrite)
    if not args.quiet:
        covered = int(result.coverage.sum())
        print(f"{output}: {covered} texels covered, {result.misses} missed "
              f"({100.0 * result.misses / max(covered, 1):.2f}%), {result.rays} rays, "
              f"{args.convention}")
        if result.height is not None:
            print(f"{targets['height']}: 0.5 + height / {2 * scale:.6g} (height in mesh units)")
        for name in ("ao", "miss"):
            if name in targets:
                print(targets[name])
    return 0


def _quantise(values, bits: int):
    import numpy as np
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    return (np.clip(values, 0, 1) * top + 0.5).astype(dtype)
