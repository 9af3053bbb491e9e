"""``heightnorm normal``: image files -> normal-map files, one or a batch, with a preview."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..batch.files import DEFAULT_MAX_MEMORY
from ..formats.images import PNG_COMPRESSION, WRITE_BITS
from ..preview.settings import SHAPES
from ..settings import ALPHA_MODES, DEFAULT_STRENGTH, DETAIL_SIGMAS, EDGES, FILTERS, SOURCES
from ..texture.write import TEXTURE_EXTENSIONS
from .common import (
    EXIT_FAILED,
    USER_ERRORS,
    background_colour,
    band_weights,
    byte_size,
    device_parent,
    directx_parent,
    error,
    finite_float,
    image_size,
    light_direction,
    make_out_dir,
    map_settings,
    note,
    overwrite_parent,
    positive_int,
    progress,
    quiet_parent,
    sigma_pixels,
    zlib_level,
)
from .settings import add_like_argument, apply_like
from .texture_options import add_texture_options, texture_settings


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "normal", help="make normal maps from images or height maps",
        parents=[directx_parent(), overwrite_parent(), quiet_parent(), device_parent()],
        description="Make a tangent-space normal map from each INPUT image (its luminance, a "
                    "channel, or a height map), written as '<stem>_normal.png' beside it unless "
                    "-o is given. Output is OpenGL (Y+) unless --directx; normal maps are "
                    "stored as raw data, not sRGB.")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="image or height-map files, folders (their image files) or quoted glob "
                        "patterns such as 'textures/*.png'")
    p.add_argument("-o", "--output", metavar="OUTPUT",
                   help="output file (one INPUT only); the extension picks the format: "
                        f"{', '.join(sorted(WRITE_BITS))}")
    g = p.add_argument_group("batches and large files")
    g.add_argument("--out-dir", metavar="DIR",
                   help="write outputs into DIR (created if missing) instead of beside each input")
    g.add_argument("--suffix", default="_normal",
                   help="appended to each input's stem to name its output; files already ending "
                        "in it are left out of folders and globs (default: %(default)s)")
    g.add_argument("--format", choices=sorted({e.lstrip(".") for e in WRITE_BITS} - {"gif"}
                                              | {e.lstrip(".") for e in TEXTURE_EXTENSIONS}),
                   help="format (extension) of outputs named after their inputs (default: png, "
                        "exr for --bits 32); jpg is lossy even at its quality 98 and 4:4:4 "
                        "chroma: normals off by ~1 degree on average, 5 at worst, on the sample; "
                        "dds and ktx2 are GPU textures (see the texture options)")
    g.add_argument("-j", "--jobs", type=positive_int, default=os.cpu_count() or 1, metavar="N",
                   help="files converted at once, overlapping reading, computing and writing "
                        "(default: the number of cores, %(default)s)")
    g.add_argument("--skip-existing", action="store_true",
                   help="skip inputs whose output exists (default: report them as errors)")
    g.add_argument("--max-memory", type=byte_size, default=DEFAULT_MAX_MEMORY, metavar="SIZE",
                   help="memory budget per image, e.g. 512M or 4G; larger images are processed "
                        "in bands, with identical results (default: 2G)")
    g.add_argument("--tile-rows", type=positive_int, metavar="N",
                   help="process every image in bands of N rows")
    add_height_options(p)
    add_normals_options(p)
    add_detail_options(p)
    _add_output_options(p)
    add_like_argument(p)
    _add_normal_preview_options(p)
    add_texture_options(p)
    p.set_defaults(parser=p)  # run() reports usage errors through it


def _add_normal_preview_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("preview (one INPUT)")
    g.add_argument("--preview", metavar="IMAGE",
                   help="also render the new map on a lit shape to IMAGE (see 'heightnorm "
                        "preview'), in the map's convention")
    g.add_argument("--preview-shape", choices=SHAPES, default="sphere",
                   help="shape of --preview (default: %(default)s)")
    g.add_argument("--preview-size", type=image_size, default=(512, 512), metavar="WxH",
                   help="size of --preview (default: 512x512)")
    g.add_argument("--preview-light", type=light_direction, metavar="X,Y,Z",
                   help="light of --preview, toward the light in camera space")
    g.add_argument("--preview-albedo", metavar="IMAGE",
                   help="colour texture for --preview ('input' for the INPUT image itself)")
    g.add_argument("--preview-background", type=background_colour, metavar="R,G,B",
                   help="background of --preview, sRGB 0-255 or #rrggbb")


def add_height_options(p: argparse.ArgumentParser) -> None:
    """``--source``, ``--srgb``, ``--invert-height``: how an image becomes a height (shared by
    every command that starts from an image)."""
    g = p.add_argument_group("height")
    g.add_argument("--source", choices=SOURCES, default="luminance",
                   help="how colour channels become height: Rec. 709 luminance, the average, "
                        "max or min of RGB, one channel, or alpha (default: %(default)s; a grey "
                        "image is its own height)")
    g.add_argument("--srgb", action="store_true",
                   help="decode sRGB-encoded colour to linear before combining channels")
    g.add_argument("--invert-height", dest="invert", action="store_true",
                   help="dark is high (h -> 1 - h)")


def add_normals_options(p: argparse.ArgumentParser) -> None:
    """``--strength``, ``--filter``, ``--edge``, ``--invert-x``, ``--invert-y`` (``--directx``
    comes from :func:`heightnorm.cli.common.directx_parent`)."""
    g = p.add_argument_group("normals")
    g.add_argument("-s", "--strength", type=finite_float, default=DEFAULT_STRENGTH,
                   metavar="S", help="gain on the slopes, height units per pixel; negative "
                                     "inverts the relief (default: %(default)g)")
    g.add_argument("--filter", choices=tuple(FILTERS), default="sobel3",
                   help="derivative filter, each normalised so a unit ramp has slope 1 "
                        "(default: %(default)s)")
    g.add_argument("--edge", choices=tuple(EDGES), default="wrap",
                   help="pixels beyond the border: wrap (tileable), clamp (repeat the border), "
                        "mirror (reflect about it) (default: %(default)s)")
    g.add_argument("--invert-x", action="store_true", help="negate the red (x) component")
    g.add_argument("--invert-y", action="store_true", help="negate the green (y) component")


def add_detail_options(p: argparse.ArgumentParser) -> None:
    """``--dequantize``, ``--flatten``, ``--blur``, ``--detail``: the detail stage on the height."""
    g = p.add_argument_group(
        "detail", "applied to the height before the normals, in this order: dequantize, flatten, "
                  "blur, detail bands (see the README's 'Settings for real height maps vs "
                  "photos')")
    g.add_argument("--dequantize", action="store_true",
                   help="smooth the staircase of 8-bit heights (stripes on gentle slopes): each "
                        "pixel moves by at most half a level, so edges stay")
    g.add_argument("--flatten", type=sigma_pixels, default=None, metavar="SIGMA",
                   help="subtract the height blurred with this sigma in pixels, removing "
                        "large-scale shading baked into photos (try 1/16 of the image width; "
                        "default: off)")
    g.add_argument("--blur", type=sigma_pixels, default=0.0, metavar="SIGMA",
                   help="Gaussian blur of the height, sigma in pixels, against photo noise "
                        "(try 1-2; default: 0, off)")
    bands = ", ".join(f"{s:g}" for s in DETAIL_SIGMAS)
    g.add_argument("--detail", type=band_weights, default=None, metavar="W0,W1,W2,W3",
                   help=f"weights of four detail bands, fine to large, split at Gaussian sigmas "
                        f"{bands} pixels; 1,1,1,1 is the plain height, 0.5,1,1.5,2 favours the "
                        f"large shapes; write --detail=-1,... for a negative first weight "
                        f"(default: off)")


def _add_output_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("output")
    g.add_argument("--bits", type=int, choices=(8, 16, 32), default=8,
                   help="bits per channel: 8, 16 (PNG/TIFF; half for EXR) or 32 (float, EXR or "
                        "TIFF) (default: %(default)s); BC5 textures are 8-bit (refused with "
                        "--bits)")
    g.add_argument("--alpha", choices=ALPHA_MODES, default="none",
                   help="alpha channel of the output: none (RGB), keep (the input's alpha, when "
                        "it has one) or height (the extracted height, before any detail step) "
                        "(default: %(default)s)")
    g.add_argument("--png-compression", type=zlib_level, default=PNG_COMPRESSION, metavar="N",
                   help="zlib level 0-9 for PNG output, 9 is smallest and slowest; TIFF "
                        "output uses LZW up to 3 and ZIP above (default: %(default)s)")


def run(args) -> int:
    parser = args.parser
    from ..batch.paths import default_output_path, expand_inputs
    from ..batch.pool import convert_batch

    apply_like(args, getattr(args, "command_line", None))
    inputs, problems = expand_inputs(args.inputs, suffix=args.suffix)
    if args.output is not None and problems:  # name what is wrong with the INPUT first
        parser.error("; ".join(problems))
    if args.output is not None and (len(inputs) != 1 or args.out_dir):
        parser.error("-o/--output takes exactly one INPUT file and no --out-dir; use "
                     "--out-dir for several inputs")
    for message in problems:
        error(message)
    extension = "." + (args.format or ("exr" if args.bits == 32 else "png"))
    if args.out_dir:
        make_out_dir(args.out_dir)
    pairs, owner = [], {}
    failed = len(problems)
    for name in inputs:
        output = Path(args.output) if args.output else default_output_path(
            name, out_dir=args.out_dir, suffix=args.suffix, extension=extension)
        key = os.path.abspath(output)
        if key in owner:
            error(f"{name}: its output {output} is also the output of {owner[key]}; skipped")
            failed += 1
            continue
        owner[key] = name
        pairs.append((name, output))

    bar = progress(len(pairs), args.quiet)

    def report(inp, status, detail):
        if status == "failed":
            error(detail)
        elif status == "skipped":
            if not args.quiet:
                note(f"skipped {inp}: {detail}", bar)
        elif not args.quiet:
            if bar is not None:
                bar.write(detail, file=sys.stdout)
            else:
                print(detail, flush=True)
        if bar is not None:
            bar.update(1)

    texture = texture_settings(args, [output for _, output in pairs])
    options = dict(settings=map_settings(args), overwrite=args.overwrite, texture=texture,
                   png_compression=args.png_compression, max_memory=args.max_memory,
                   tile_rows=args.tile_rows, device=args.device)
    preview = _normal_preview_hook(args, parser)
    if preview is not None and pairs:
        try:
            preview.check(*pairs[0])
        except USER_ERRORS as exc:
            if args.debug:
                raise
            error(str(exc))
            return EXIT_FAILED
    try:
        result = convert_batch(pairs, jobs=args.jobs, skip_existing=args.skip_existing,
                               on_done=report, errors=() if args.debug else USER_ERRORS,
                               **options)
    finally:
        if bar is not None:
            bar.close()
    failed += len(result.failed)
    if preview is not None and result.converted:
        from ..formats.images import read_image
        name, output = result.converted[0]
        try:
            preview.write(name, read_image(output))
        except USER_ERRORS as exc:
            if args.debug:
                raise
            error(str(exc))
            return EXIT_FAILED
        if not args.quiet:
            print(preview.path)
    if len(args.inputs) > 1 or len(inputs) > 1 or problems:
        if not args.quiet:
            print(f"heightnorm: converted {len(result.converted)}, skipped "
                  f"{len(result.skipped)}, failed {failed}", file=sys.stderr)
    return EXIT_FAILED if failed else 0


class _NormalPreview:
    """``heightnorm normal --preview``: render the map just made (see heightnorm.cli.preview)."""

    def __init__(self, args):
        self.args = args
        self.path = Path(args.preview)

    def check(self, input_name, output) -> None:
        """Refuse a preview output that would fail, before the conversion writes anything."""
        from ..batch.paths import check_output_path
        if Path(output).resolve() == self.path.resolve():
            raise ValueError(f"{self.path}: --preview is the normal-map output")
        albedo = self.args.preview_albedo
        if albedo not in (None, "input") and not Path(albedo).is_file():
            raise FileNotFoundError(f"{albedo}: no such file (--preview-albedo)")
        for other in (input_name, albedo):
            if other not in (None, "input"):
                check_output_path(other, self.path, overwrite=self.args.overwrite)

    def write(self, input_name, packed) -> None:
        from ..formats.images import read_image, write_image
        from ..preview.render import DEFAULT_BACKGROUND, DEFAULT_LIGHT, render_preview
        a = self.args
        albedo = None
        if a.preview_albedo is not None:
            albedo = read_image(input_name if a.preview_albedo == "input" else a.preview_albedo)
        image = render_preview(
            packed[..., :3], albedo=albedo, shape=a.preview_shape, size=a.preview_size,
            light=a.preview_light or DEFAULT_LIGHT, convention=a.convention,
            background=a.preview_background or DEFAULT_BACKGROUND,
            float_encoding="packed", albedo_srgb=albedo is None or albedo.dtype.kind == "u",
            device=a.device)
        write_image(self.path, image, srgb=True, overwrite=a.overwrite)


def _normal_preview_hook(args, parser):
    if getattr(args, "preview", None) is None:
        return None
    if len(args.inputs) > 1:
        parser.error("--preview takes one INPUT")
    return _NormalPreview(args)
