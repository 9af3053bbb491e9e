"""``heightnorm maps``: a set of material maps (normal, height, AO, curvature, ...) per image.

Every map of a set comes from one height field: the image's height (``--source``, ``--srgb``,
``--invert-height``) after the detail options (``--dequantize``, ``--flatten``, ``--blur``,
``--detail``), computed once per input.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .common import (
    device_parent,
    directx_parent,
    error,
    finite_float,
    image_size,
    integer_in,
    make_out_dir,
    overwrite_parent,
    quiet_parent,
    sigma_pixels,
)
from .normal import add_detail_options, add_height_options, add_normals_options

#: Every map the command can write, in the order it writes them.
MAP_NAMES = ("normal", "height", "ao", "curvature", "convexity", "concavity", "cavity")
DEFAULT_MAPS = ("normal", "height", "ao", "curvature")
#: Default K of ``<stem>_curvature.png = 0.5 + K * curvature`` (curvature in 1/pixels): the
#: image saturates where |curvature| >= 0.5 / K, a radius of curvature of 2K pixels or less.
DEFAULT_CURVATURE_SCALE = 1.0


def map_list(text: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    unknown = [n for n in names if n not in MAP_NAMES]
    if not names or unknown:
        raise argparse.ArgumentTypeError(
            f"must be a comma-separated list of {', '.join(MAP_NAMES)}, not {text!r}")
    return names


def add_parser(subparsers) -> None:
    from ..maps.ao import (
        DEFAULT_AO_DIRECTIONS,
        DEFAULT_AO_RADIUS,
        DEFAULT_CAVITY_RADIUS,
        MAX_AO_DIRECTIONS,
        MAX_AO_RADIUS,
    )
    p = subparsers.add_parser(
        "maps", parents=[directx_parent(), device_parent(), overwrite_parent(), quiet_parent()],
        help="make a material set (normal, height, AO, curvature, ...) from images",
        description="Make a set of material maps from each INPUT image, all from one height "
                    "field: '<stem>_normal.png' (OpenGL unless --directx), '<stem>_height.png' "
                    "(16-bit), '<stem>_ao.png' (ambient occlusion, 1 = open), "
                    "'<stem>_curvature.png' (0.5 + K * mean curvature), '<stem>_convexity.png', "
                    "'<stem>_concavity.png' (2K * the positive / negative part), "
                    "'<stem>_cavity.png' (short-radius AO), written beside each input or in "
                    "--out-dir, as linear data; the .glb of --gltf always holds an OpenGL map, "
                    "as glTF requires. See docs/maps.md for the definitions.")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="image or height-map files, folders (their image files) or quoted glob "
                        "patterns such as 'textures/*.png'")
    p.add_argument("--out-dir", metavar="DIR",
                   help="write the maps into DIR (created if missing) instead of beside each "
                        "input")
    p.add_argument("--maps", type=map_list, default=DEFAULT_MAPS, metavar="LIST",
                   help=f"which maps, comma-separated, from {','.join(MAP_NAMES)} "
                        f"(default: {','.join(DEFAULT_MAPS)})")
    p.add_argument("--bits", type=int, choices=(8, 16), default=8,
                   help="bits per channel of the maps; the height map is always 16-bit "
                        "(default: %(default)s)")
    p.add_argument("--gltf", action="store_true",
                   help="also write '<stem>.glb': a quad with the input as base colour (sRGB), "
                        "the normal map and the AO (occlusion), for glTF viewers and Blender")
    p.add_argument("--preview", metavar="IMAGE",
                   help="also render the set on a lit sphere to IMAGE: the normal map, the "
                        "input as albedo, shaded by the AO (one INPUT)")
    p.add_argument("--preview-size", type=image_size, default=(512, 512), metavar="WxH",
                   help="size of --preview (default: 512x512)")
    add_height_options(p)
    add_normals_options(p)
    add_detail_options(p)
    g = p.add_argument_group("ambient occlusion, curvature, cavity")
    g.add_argument("--ao-radius", type=_radius, default=DEFAULT_AO_RADIUS, metavar="R",
                   help=f"reach of the occlusion in pixels, 1-{MAX_AO_RADIUS:g} "
                        f"(default: %(default)g)")
    g.add_argument("--ao-directions", type=integer_in(1, MAX_AO_DIRECTIONS),
                   default=DEFAULT_AO_DIRECTIONS, metavar="N",
                   help="azimuths sampled by the AO and cavity (default: %(default)s)")
    g.add_argument("--cavity-radius", type=_radius, default=DEFAULT_CAVITY_RADIUS, metavar="R",
                   help="reach of the cavity map's occlusion in pixels (default: %(default)g)")
    g.add_argument("--curvature-sigma", type=sigma_pixels, default=0.0, metavar="S",
                   help="blur before the curvature, pixels: 0 the finest, larger the broad "
                        "shapes (default: 0)")
    g.add_argument("--curvature-scale", type=finite_float, default=DEFAULT_CURVATURE_SCALE,
                   metavar="K",
                   help="curvature.png = 0.5 + K * curvature (1/pixels), clamped to [0, 1]; "
                        "convexity/concavity.png = 2K * their value (default: %(default)g)")


def _radius(text: str) -> float:
    from ..maps.ao import MAX_AO_RADIUS
    value = finite_float(text)
    if not 1.0 <= value <= MAX_AO_RADIUS:
        raise argparse.ArgumentTypeError(f"must be a radius in pixels from 1 to "
                                         f"{MAX_AO_RADIUS:g}, not {text!r}")
    return value


def output_paths(input_path, args) -> dict[str, Path]:
    """Map name (and 'gltf') -> output file of one input."""
    from ..batch.files import default_output_path
    names = list(args.maps)
    paths = {name: default_output_path(input_path, out_dir=args.out_dir, suffix=f"_{name}")
             for name in names}
    if args.gltf:
        paths["gltf"] = default_output_path(input_path, out_dir=args.out_dir, suffix="",
                                            extension=".glb")
    return paths


def _quantize(values: np.ndarray, bits: int) -> np.ndarray:
    top = (1 << bits) - 1
    return np.round(np.clip(values, 0.0, 1.0) * top).astype(np.uint8 if bits == 8
                                                              else np.uint16)


def filtered_height(image: np.ndarray, args) -> np.ndarray:
    """The image's height after the detail options, exactly as ``heightnorm normal`` forms it:
    dequantize works in levels of the input (1/255, 1/65535; 1/255 for float images) and in the
    sRGB-encoded domain with --srgb, as :func:`heightnorm.normal_map` does."""
    import pyopencl as cl

    import heightnorm as hn

    from ..cl.runtime import get_runtime
    from ..maps.detail import FLOAT_LEVEL, DetailSettings, enqueue_detail
    height = hn.height_from_image(image, source=args.source, srgb=args.srgb,
                                  invert=args.invert, device=args.device)
    settings = DetailSettings(args.blur, args.detail, args.flatten, args.dequantize)
    if not settings.active:
        return height
    level = 1.0 / np.iinfo(image.dtype).max if image.dtype.kind == "u" else FLOAT_LEVEL
    rt = get_runtime(args.device)
    out = np.empty(height.shape, np.float32)
    src = rt.input_buffer(height)
    dst = rt.output_buffer(out)
    result, events = enqueue_detail(rt, src, height.shape, settings, edge=args.edge,
                                    level=level, srgb=args.srgb, invert=args.invert)
    copy = cl.enqueue_copy(rt.queue, dst, result, byte_count=out.nbytes, wait_for=events)
    rt.read_into(out, dst, wait_for=[copy])
    return out


def compute_set(image: np.ndarray, args, step=lambda: None) -> dict[str, np.ndarray]:
    """Every map ``args`` asks for (plus what --gltf/--preview need) from one image, as the
    arrays written to disk (and 'ao_float', the AO as float32); ``step()`` after each of the
    :func:`stages`."""
    import heightnorm as hn
    edge, strength = args.edge, args.strength
    height = filtered_height(image, args)
    step()
    wanted = set(args.maps)
    extra = args.gltf or args.preview is not None
    out: dict[str, np.ndarray] = {}
    normal_options = dict(strength=strength, filter=args.filter, edge=edge,
                          invert_x=args.invert_x, invert_y=args.invert_y, device=args.device)
    if "normal" in wanted or extra:
        normals = hn.height_to_normal(height, convention=args.convention, **normal_options)
        out["normal"] = hn.pack_normals(normals, bits=args.bits)
        if extra and args.convention != "opengl":
            out["normal_opengl"] = hn.pack_normals(
                hn.height_to_normal(height, convention="opengl", **normal_options),
                bits=args.bits)
        step()
    if "height" in wanted:
        low, high = float(height.min()), float(height.max())
        if low < 0.0 or high > 1.0:  # detail options can leave [0, 1]: fit it in
            span = high - low
            fitted = (height - low) / span if span > 0 else np.zeros_like(height)
        else:
            fitted = height
        out["height"] = _quantize(fitted, 16)
        step()
    if "ao" in wanted or extra:
        out["ao_float"] = hn.ambient_occlusion(height, strength=strength, radius=args.ao_radius,
                                               directions=args.ao_directions, edge=edge,
                                               device=args.device)
        out["ao"] = _quantize(out["ao_float"], args.bits)
        step()
    if wanted & {"curvature", "convexity", "concavity"}:
        k = hn.curvature(height, strength=strength, sigma=args.curvature_sigma, edge=edge,
                         device=args.device)
        scale = args.curvature_scale
        out["curvature"] = _quantize(0.5 + scale * k, args.bits)
        out["convexity"] = _quantize(2 * scale * np.maximum(k, 0), args.bits)
        out["concavity"] = _quantize(2 * scale * np.maximum(-k, 0), args.bits)
        step()
    if "cavity" in wanted:
        out["cavity"] = _quantize(hn.cavity(height, strength=strength, radius=args.cavity_radius,
                                            directions=args.ao_directions, edge=edge,
                                            device=args.device), args.bits)
        step()
    return out


def stages(args) -> int:
    """How many times :func:`compute_set` calls ``step``: the height, then each map group."""
    wanted = set(args.maps)
    extra = args.gltf or args.preview is not None
    return 1 + sum(bool(x) for x in ("normal" in wanted or extra, "height" in wanted,
                                     "ao" in wanted or extra,
                                     wanted & {"curvature", "convexity", "concavity"},
                                     "cavity" in wanted))


def _check_outputs(name: Path, paths: dict, args) -> None:
    from ..batch.files import check_output_path
    for path in paths.values():
        check_output_path(name, path, overwrite=args.overwrite)
    if args.preview is not None:
        check_output_path(name, args.preview, overwrite=args.overwrite)
        if Path(args.preview).resolve() in {p.resolve() for p in paths.values()}:
            raise ValueError(f"{args.preview}: --preview is also one of the maps")


def _write_set(name: Path, image: np.ndarray, maps: dict, paths: dict, args) -> list[Path]:
    from ..formats.images import write_image
    written = []
    for key, path in paths.items():
        if key == "gltf":
            from ..formats.gltf import write_gltf
            write_gltf(path, albedo=image, normal=maps.get("normal_opengl", maps["normal"]),
                       occlusion=maps["ao_float"], overwrite=args.overwrite)
        else:
            write_image(path, maps[key], overwrite=args.overwrite)
        written.append(path)
    if args.preview is not None:
        from ..preview.render import render_preview
        preview = render_preview(maps["normal"], albedo=image, shape="sphere",
                                 size=tuple(args.preview_size), convention=args.convention,
                                 float_encoding="packed", occlusion=maps["ao_float"],
                                 albedo_srgb=image.dtype.kind == "u", device=args.device)
        write_image(args.preview, preview, srgb=True, overwrite=args.overwrite)
        written.append(Path(args.preview))
    return written


def run(args) -> int:
    from ..batch.files import expand_inputs
    from ..formats.images import read_image
    inputs, problems = expand_inputs(args.inputs, suffix="_normal")
    # Leave earlier outputs of this command out of folders and globs.
    explicit = {os.path.abspath(p) for p in args.inputs}
    inputs = [p for p in inputs if os.path.abspath(p) in explicit
              or not any(p.stem.endswith(f"_{m}") for m in MAP_NAMES)]
    for message in problems:
        error(message)
    if args.preview is not None and len(inputs) != 1:
        raise ValueError("--preview takes exactly one INPUT")
    if args.gltf:
        try:
            import pygltflib  # noqa: F401
        except ImportError:
            raise ValueError("--gltf needs pygltflib: pip install pygltflib") from None
    if args.out_dir:
        make_out_dir(args.out_dir)
    failed = len(problems)
    done = 0
    owners: dict[str, Path] = {}
    bar = None
    if not args.quiet and inputs and sys.stderr.isatty():  # maps of large images take a while
        from tqdm import tqdm
        bar = tqdm(total=len(inputs) * stages(args), unit="map", file=sys.stderr,
                   dynamic_ncols=True)
    step = (lambda: bar.update(1)) if bar is not None else (lambda: None)
    try:
        for name in inputs:
            done_before = bar.n if bar is not None else 0
            try:
                paths = output_paths(name, args)
                for path in paths.values():
                    key = os.path.abspath(path)
                    if key in owners:
                        raise ValueError(f"{name}: its output {path} is also an output of "
                                         f"{owners[key]}")
                _check_outputs(name, paths, args)
                image = read_image(name)
                if image.dtype.kind == "f" and not np.isfinite(image).all():
                    raise ValueError(f"{name}: contains NaN or infinite values")
                maps = compute_set(image, args, step)
                written = _write_set(name, image, maps, paths, args)
                for path in paths.values():
                    owners[os.path.abspath(path)] = name
                done += 1
                if not args.quiet:
                    for path in written:
                        (bar.write if bar is not None else print)(str(path))
            except (ValueError, TypeError, OSError) as exc:
                if getattr(args, "debug", False):
                    raise
                failed += 1
                message = str(exc)
                error(message if str(name) in message else f"{name}: {message}")
            if bar is not None:  # a failed input still counts all its stages
                bar.update(done_before + stages(args) - bar.n)
    finally:
        if bar is not None:
            bar.close()
    if (len(inputs) > 1 or problems) and not args.quiet:
        print(f"heightnorm: made {done} sets, failed {failed}", file=sys.stderr)
    return 1 if failed else 0
