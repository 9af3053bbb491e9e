"""The ``heightnorm`` command line: a thin layer over the library.

User errors print one line ``heightnorm: error: ...`` naming the file or argument, with a non-zero
exit code and no traceback (``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import signal
import sys
from pathlib import Path
from typing import NoReturn

from .. import __version__
from ..maps.detail import DETAIL_SIGMAS, MAX_SIGMA
from ..errors import HeightnormError
from ..batch.files import ALPHA_MODES, DEFAULT_MAX_MEMORY
from ..maps.height import SOURCES
from ..formats.images import PNG_COMPRESSION, WRITE_BITS
from ..maps.normals import DEFAULT_STRENGTH, EDGES, FILTERS

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

USER_ERRORS = (ValueError, TypeError, OSError, HeightnormError)

#: Subcommands that live in modules of their own (see :mod:`heightnorm.cli.common`):
#: command name -> module name under ``heightnorm.cli``, in the order ``--help`` lists them.
COMMANDS: dict[str, str] = {}


def _command_module(name: str):
    return importlib.import_module(f"{__name__}.{COMMANDS[name]}")


class Terminated(Exception):
    """Raised in the main thread on SIGTERM, so cleanup (temporary files) runs as on Ctrl-C."""


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return value


def integer_in(low: int, high: int | None = None):
    """An argparse type: an integer from ``low`` to ``high`` (no upper bound if None)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < low or (high is not None and value > high):
            wanted = "a positive integer" if (low, high) == (1, None) else \
                f"an integer {low}-{high}" if high is not None else f"an integer >= {low}"
            raise argparse.ArgumentTypeError(f"must be {wanted}, not {text!r}")
        return value
    return parse


positive_int = integer_in(1)
zlib_level = integer_in(0, 9)
frame_count = integer_in(1, 1000)


def byte_size(text: str) -> int:
    """'2G', '512M', '64k' or a plain number of bytes."""
    units = {"": 1, "B": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    body = text.strip().upper().removesuffix("IB").removesuffix("B")
    unit = body[-1:] if body[-1:] in units else ""
    try:
        value = float(body[:-1] if unit else body) * units[unit]
    except ValueError:
        value = 0
    if not math.isfinite(value) or value < 1:
        raise argparse.ArgumentTypeError(f"must be a size such as 512M or 2G, not {text!r}")
    return int(value)


def sigma_pixels(text: str) -> float:
    """A Gaussian sigma in pixels: a finite number 0..MAX_SIGMA (0 is off)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or not 0.0 <= value <= MAX_SIGMA:
        raise argparse.ArgumentTypeError(f"must be a sigma in pixels from 0 to {MAX_SIGMA:g}, "
                                         f"not {text!r}")
    return value


def band_weights(text: str) -> tuple[float, float, float, float]:
    """Four comma-separated finite weights, fine to large: 'W0,W1,W2,W3'."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"must be 4 comma-separated weights W0,W1,W2,W3 "
                                         f"(fine to large), not {text!r}")
    weights = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {part!r} in {text!r}") from None
        if not math.isfinite(value) or abs(value) > 1e6:
            raise argparse.ArgumentTypeError(f"weights must be finite numbers with |w| <= 1e6, "
                                             f"not {part!r} in {text!r}")
        weights.append(value)
    return tuple(weights)


def detail_options(args) -> dict:
    """The detail-stage keyword arguments of normal_map / convert_file from parsed ``args``."""
    return dict(blur=args.blur, detail=args.detail, flatten=args.flatten,
                dequantize=args.dequantize)


def light_direction(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        xyz = tuple(float(part) for part in parts)
    except ValueError:
        xyz = ()
    if len(xyz) != 3 or not all(math.isfinite(c) for c in xyz):
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z (toward the light; +x "
                                         f"right, +y up, +z toward the viewer), not {text!r}")
    if not any(xyz):
        raise argparse.ArgumentTypeError(f"the light direction must not be zero, not {text!r}")
    return xyz


def background_colour(text: str) -> tuple[int, int, int]:
    """``R,G,B`` (0-255 each, sRGB) or ``#rrggbb``."""
    value = text.strip()
    try:
        if value.startswith("#") and len(value) == 7:
            rgb = tuple(int(value[i:i + 2], 16) for i in (1, 3, 5))
        else:
            rgb = tuple(int(part) for part in value.split(","))
    except ValueError:
        rgb = ()
    if len(rgb) != 3 or not all(0 <= c <= 255 for c in rgb):
        raise argparse.ArgumentTypeError(f"expected a colour R,G,B of integers 0-255 (sRGB) or "
                                         f"#rrggbb, not {text!r}")
    return rgb


def image_size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    try:
        values = tuple(int(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) == 1:
        values = values * 2
    if len(values) != 2 or not all(1 <= v <= 16384 for v in values):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (or one number for a square), "
                                         f"each 1 to 16384, not {text!r}")
    return values


def _add_preview_parser(sub) -> None:
    from ..preview.render import (DEFAULT_AMBIENT, DEFAULT_BACKGROUND, DEFAULT_LIGHT, DEFAULT_SHININESS,
                          DEFAULT_SIZE, DEFAULT_SPECULAR, SHAPES)
    p = sub.add_parser(
        "preview", help="render a normal map on a lit quad, sphere or cube",
        description="Render NORMAL_MAP (a tangent-space normal map, OpenGL unless --directx) on "
                    "a lit, normal-mapped quad, sphere or cube: ambient + Lambert + Blinn-Phong "
                    "from one directional light, times an optional albedo, as an sRGB image. "
                    "Written as '<stem>_preview.png' beside the map unless -o is given.")
    p.add_argument("normal_map", metavar="NORMAL_MAP", help="normal-map image file")
    p.add_argument("-o", "--output", metavar="OUTPUT",
                   help="output image; with --frames a .gif animation, or numbered images from "
                        "a pattern such as frames_%%03d.png (or --png-frames)")
    p.add_argument("--albedo", metavar="IMAGE",
                   help="colour texture multiplied into the shading (integer images are "
                        "sRGB-decoded, float images taken as linear)")
    p.add_argument("--shape", choices=SHAPES, default="quad",
                   help="mesh: a camera-facing quad, a UV sphere or a cube "
                        "(default: %(default)s)")
    p.add_argument("--light", type=light_direction, default=DEFAULT_LIGHT, metavar="X,Y,Z",
                   help="direction toward the light in camera space: +x right, +y up, +z toward "
                        "the viewer (default: %s)" % ",".join(f"{c:g}" for c in DEFAULT_LIGHT))
    for name, what in (("yaw", "about the vertical axis (positive shows the left side)"),
                       ("pitch", "about the horizontal axis (positive shows the top)"),
                       ("roll", "about the view axis (positive is counter-clockwise)")):
        p.add_argument(f"--{name}", type=finite_float, default=0.0, metavar="DEG",
                       help=f"turn the object {what}, degrees (default: 0)")
    p.add_argument("--size", type=image_size, default=DEFAULT_SIZE, metavar="WxH",
                   help="image size in pixels, width x height (default: %dx%d)" % DEFAULT_SIZE)
    p.add_argument("--directx", dest="convention", action="store_const", const="directx",
                   default="opengl",
                   help="the map is DirectX (Y-, green down); default OpenGL (Y+, green up)")
    p.add_argument("--strength", type=finite_float, default=1.0, metavar="S",
                   help="scale the map's tilt: 1 as stored, 0 flat, 2 exaggerated "
                        "(default: %(default)g)")
    p.add_argument("--ambient", type=finite_float, default=DEFAULT_AMBIENT, metavar="A",
                   help="fraction of the albedo lit where the light does not reach, 0-1 "
                        "(default: %(default)g)")
    p.add_argument("--specular", type=finite_float, default=DEFAULT_SPECULAR, metavar="K",
                   help="Blinn-Phong highlight intensity (default: %(default)g)")
    p.add_argument("--shininess", type=finite_float, default=DEFAULT_SHININESS, metavar="N",
                   help="Blinn-Phong exponent (default: %(default)g)")
    p.add_argument("--background", type=background_colour, default=DEFAULT_BACKGROUND,
                   metavar="R,G,B",
                   help="colour where the object is not, sRGB 0-255 or #rrggbb (default: %s)"
                        % ",".join(str(c) for c in DEFAULT_BACKGROUND))
    p.add_argument("--compare", action="store_true",
                   help="two panels side by side: the shape lit without the normal map (left) "
                        "and with it (right)")
    p.add_argument("--frames", type=frame_count, metavar="N",
                   help="an animation of N frames with the light circling the object")
    p.add_argument("--fps", type=finite_float, default=12.0, metavar="F",
                   help="frames per second of a GIF animation (default: %(default)g)")
    p.add_argument("--png-frames", action="store_true",
                   help="write --frames as numbered images OUTPUT_000.png, ... instead of a GIF")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--device", metavar="SPEC",
                   help="OpenCL device: gpu, cpu, P:D indices or part of a name from "
                        "'heightnorm devices'")


def _add_normal_preview_options(p: argparse.ArgumentParser) -> None:
    from ..preview.render import SHAPES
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


def _add_normal_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("height")
    g.add_argument("--source", choices=SOURCES, default="luminance",
                   help="how colour channels become height: Rec. 709 luminance, the average, "
                        "max or min of RGB, one channel, or alpha (default: %(default)s; a grey "
                        "image is its own height)")
    g.add_argument("--srgb", action="store_true",
                   help="decode sRGB-encoded colour to linear before combining channels")
    g.add_argument("--invert-height", action="store_true", help="dark is high (h -> 1 - h)")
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
    g.add_argument("--directx", dest="convention", action="store_const", const="directx",
                   default="opengl",
                   help="DirectX convention (Y-, green down: Unreal, 3ds Max, Substance); the "
                        "default is OpenGL (Y+, green up: Blender, Unity, glTF, Maya)")
    g.add_argument("--invert-x", action="store_true", help="negate the red (x) component")
    g.add_argument("--invert-y", action="store_true", help="negate the green (y) component")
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
    g = p.add_argument_group("output")
    g.add_argument("--bits", type=int, choices=(8, 16, 32), default=8,
                   help="bits per channel: 8, 16 (PNG/TIFF; half for EXR) or 32 (float, EXR or "
                        "TIFF) (default: %(default)s)")
    g.add_argument("--alpha", choices=ALPHA_MODES, default="none",
                   help="alpha channel of the output: none (RGB), keep (the input's alpha, when "
                        "it has one) or height (the extracted height, before any detail step) "
                        "(default: %(default)s)")
    g.add_argument("--png-compression", type=zlib_level, default=PNG_COMPRESSION, metavar="N",
                   help="zlib level 0-9 for PNG output, 9 is smallest and slowest; TIFF "
                        "output uses LZW up to 3 and ZIP above (default: %(default)s)")
    g.add_argument("--overwrite", action="store_true", help="replace existing output files "
                                                            "(never an input)")
    p.add_argument("--device", metavar="SPEC",
                   help="OpenCL device: gpu, cpu, P:D indices or part of a name from "
                        "'heightnorm devices' (default: $HEIGHTNORM_DEVICE, $PYOPENCL_CTX, the "
                        "first GPU, else the PoCL CPU device)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="heightnorm",
        description="Turn height maps and images into tangent-space normal maps (OpenCL).",
        epilog="Run 'heightnorm COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"heightnorm {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser(
        "normal", help="make normal maps from images or height maps",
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
    g.add_argument("--format", choices=sorted({e.lstrip(".") for e in WRITE_BITS} - {"gif"}),
                   help="format (extension) of outputs named after their inputs (default: png, "
                        "exr for --bits 32)")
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
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but errors (no paths, progress bar or summary)")
    _add_normal_options(p)
    _add_normal_preview_options(p)

    _add_preview_parser(sub)

    sub.add_parser("devices", help="list OpenCL devices",
                   description="List the OpenCL devices; '*' marks the one used by default.")
    for name in COMMANDS:
        _command_module(name).add_parser(sub)
    return parser


def _error(message: str) -> None:
    print(f"heightnorm: error: {message}", file=sys.stderr)


def _cmd_devices(args) -> int:
    from ..cl.runtime import list_devices, resolve_device
    default = resolve_device(None)
    for info in list_devices():
        mark = "*" if info.name == default.name.strip() and \
            info.platform == default.platform.name.strip() else " "
        print(f"{mark} {info}")
    return 0


def _progress(total: int, quiet: bool):
    """A tqdm bar on stderr when it is a terminal and there is more than one file."""
    if quiet or total < 2 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit="file", file=sys.stderr, dynamic_ncols=True)


def _cmd_normal(args, parser) -> int:
    from ..batch.files import convert_batch, default_output_path, expand_inputs

    inputs, problems = expand_inputs(args.inputs, suffix=args.suffix)
    if args.output is not None and problems:  # name what is wrong with the INPUT first
        parser.error("; ".join(problems))
    if args.output is not None and (len(inputs) != 1 or args.out_dir):
        parser.error("-o/--output takes exactly one INPUT file and no --out-dir; use "
                     "--out-dir for several inputs")
    for message in problems:
        _error(message)
    extension = "." + (args.format or ("exr" if args.bits == 32 else "png"))
    if args.out_dir:
        try:
            os.makedirs(args.out_dir, exist_ok=True)
        except OSError as exc:
            _error(f"{args.out_dir}: cannot create the output folder ({exc.strerror})")
            return EXIT_FAILED
    pairs, owner = [], {}
    failed = len(problems)
    for name in inputs:
        output = Path(args.output) if args.output else default_output_path(
            name, out_dir=args.out_dir, suffix=args.suffix, extension=extension)
        key = os.path.abspath(output)
        if key in owner:
            _error(f"{name}: its output {output} is also the output of {owner[key]}; skipped")
            failed += 1
            continue
        owner[key] = name
        pairs.append((name, output))

    bar = _progress(len(pairs), args.quiet)

    def report(inp, status, detail):
        if status == "failed":
            _error(detail)
        elif status == "skipped":
            if not args.quiet:
                _note(f"skipped {inp}: {detail}", bar)
        elif not args.quiet:
            if bar is not None:
                bar.write(detail, file=sys.stdout)
            else:
                print(detail, flush=True)
        if bar is not None:
            bar.update(1)

    options = dict(bits=args.bits, alpha=args.alpha, overwrite=args.overwrite,
                   png_compression=args.png_compression, max_memory=args.max_memory,
                   tile_rows=args.tile_rows, source=args.source, srgb=args.srgb,
                   invert=args.invert_height, strength=args.strength, filter=args.filter,
                   edge=args.edge, convention=args.convention, invert_x=args.invert_x,
                   invert_y=args.invert_y, device=args.device, **detail_options(args))
    preview = _normal_preview_hook(args, parser)
    if preview is not None and pairs:
        try:
            preview.check(*pairs[0])
        except USER_ERRORS as exc:
            if args.debug:
                raise
            _error(str(exc))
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
            _error(str(exc))
            return EXIT_FAILED
        if not args.quiet:
            print(preview.path)
    if len(args.inputs) > 1 or len(inputs) > 1 or problems:
        if not args.quiet:
            print(f"heightnorm: converted {len(result.converted)}, skipped "
                  f"{len(result.skipped)}, failed {failed}", file=sys.stderr)
    return EXIT_FAILED if failed else 0


def _note(message: str, bar=None) -> None:
    if bar is not None:
        bar.write(f"heightnorm: {message}", file=sys.stderr)
    else:
        print(f"heightnorm: {message}", file=sys.stderr)


class _NormalPreview:
    """``heightnorm normal --preview``: render the map just made (see _cmd_preview)."""

    def __init__(self, args):
        self.args = args
        self.path = Path(args.preview)

    def check(self, input_name, output) -> None:
        """Refuse a preview output that would fail, before the conversion writes anything."""
        from ..batch.files import check_output_path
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


def _frame_paths(output: Path, frames: int, png_frames: bool) -> list[Path]:
    """Numbered frame files from a printf pattern (frames_%03d.png) or OUTPUT_000.png."""
    text = str(output)
    if "%" in text:
        try:
            names = [text % k for k in range(frames)]
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{output}: not a valid frame pattern (use one %d field, such as "
                             f"frames_%03d.png)") from None
        if len(set(names)) != frames:
            raise ValueError(f"{output}: the pattern gives the same name to several frames")
        return [Path(n) for n in names]
    if png_frames:
        return [output.with_name(f"{output.stem}_{k:03d}{output.suffix}") for k in range(frames)]
    raise ValueError(f"{output}: --frames writes a .gif animation, or numbered images from a "
                     f"pattern such as frames_%03d.png or with --png-frames")


def _cmd_preview(args) -> int:
    import numpy as np

    from ..batch.files import check_output_path, default_output_path
    from ..formats.images import read_image, write_animation, write_image
    from ..preview.render import PreviewSettings, render_preview_frames
    options = dict(shape=args.shape, light=args.light, yaw=args.yaw, pitch=args.pitch,
                   roll=args.roll, size=tuple(args.size), convention=args.convention,
                   strength=args.strength, ambient=args.ambient, specular=args.specular,
                   shininess=args.shininess, background=args.background)
    PreviewSettings(**options)  # option errors before any file is read
    source = Path(args.normal_map)
    if args.output is not None:
        output = Path(args.output)
    else:
        gif = args.frames is not None and not args.png_frames
        output = default_output_path(source, suffix="_preview",
                                     extension=".gif" if gif else ".png")
    animated_gif = args.frames is not None and output.suffix.lower() == ".gif" \
        and "%" not in str(output) and not args.png_frames
    if animated_gif:
        targets = [output]
    elif args.frames is not None:
        targets = _frame_paths(output, args.frames, args.png_frames)
    else:
        if args.png_frames:
            raise ValueError("--png-frames: needs --frames N")
        targets = [output]
    if args.fps < 0.1 or args.fps > 100:
        raise ValueError(f"--fps: must be in [0.1, 100], not {args.fps:g}")
    for target in targets:
        for other in (source, args.albedo):
            if other is not None:
                check_output_path(other, target, overwrite=args.overwrite)
    normal_map = read_image(source)
    if normal_map.shape[2] == 1:
        raise ValueError(f"{source}: a normal map needs 2 to 4 channels, this image has 1")
    albedo = read_image(args.albedo) if args.albedo is not None else None
    for name, image in ((source, normal_map), (args.albedo, albedo)):
        if image is not None and image.dtype.kind == "f" and not np.isfinite(image).all():
            raise ValueError(f"{name}: contains NaN or infinite values")
    images = render_preview_frames(
        normal_map, frames=args.frames or 1, compare=args.compare, albedo=albedo,
        albedo_srgb=albedo is None or albedo.dtype.kind == "u", float_encoding="packed",
        device=args.device, **options)
    if animated_gif:
        write_animation(output, images, fps=args.fps, overwrite=args.overwrite)
    else:
        for target, image in zip(targets, images):
            write_image(target, image, srgb=True, overwrite=args.overwrite)
    if not args.quiet:
        for target in targets:
            print(target)
    return 0


def _on_sigterm(signum, frame):
    raise Terminated()


class _NativeStderrSilenced:
    """Point file descriptor 2 at /dev/null while ``sys.stderr`` keeps the real stream.

    Native libraries (libpng, libtiff, the OpenCL driver) print their own complaints straight to
    fd 2; heightnorm reports each problem in one line of its own, which already carries the
    library's message. Only done when sys.stderr really is fd 2 (not under a capturing test).
    """

    def __enter__(self):
        self.saved = None
        try:
            if sys.stderr.fileno() != 2:
                return self
        except (AttributeError, OSError, ValueError):
            return self
        sys.stderr.flush()
        real = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        self.saved = (real, sys.stderr)
        sys.stderr = open(real, "w", buffering=1, encoding=sys.stderr.encoding or "utf-8",
                          errors="backslashreplace", closefd=False)
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            real, original = self.saved
            sys.stderr.flush()
            sys.stderr = original
            os.dup2(real, 2)
            os.close(real)


_VECTOR_OPTIONS = ("--light", "--preview-light")


def _attach_negative_vectors(argv: list[str]) -> list[str]:
    """``--light -1,0,1`` as ``--light=-1,0,1``: argparse takes a value starting with '-' for an
    option unless it is a single number."""
    out = []
    k = 0
    while k < len(argv):
        token = argv[k]
        value = argv[k + 1] if k + 1 < len(argv) else ""
        if token in _VECTOR_OPTIONS and value[:1] == "-" and value[1:2] in "0123456789.":
            out.append(f"{token}={value}")
            k += 2
        else:
            out.append(token)
            k += 1
    return out


def entry_point() -> NoReturn:
    """The ``heightnorm`` command (and ``python -m heightnorm``): :func:`main`, then exit at once.

    Everything main() does is finished when it returns (outputs renamed into place, batch
    threads joined), so the process skips the interpreter's teardown (stopping OpenImageIO's
    and PoCL's threads, unloading every module), which took ~45 ms of a 0.37 s run on a 2048^2
    PNG (benchmarks/RESULTS.md, round 6). Only stdout and stderr are flushed first.
    """
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can be said
            pass
    os._exit(code)


def main(argv=None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(_attach_negative_vectors(sys.argv[1:] if argv is None else argv))
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.debug:
        os.environ["HEIGHTNORM_DEBUG"] = "1"  # build logs too (heightnorm.cl.runtime)
        return _run(args, parser)
    with _NativeStderrSilenced():
        return _run(args, parser)


def _run(args, parser) -> int:
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread
        pass
    try:
        if args.command in COMMANDS:
            return _command_module(args.command).run(args)
        if args.command == "devices":
            return _cmd_devices(args)
        if args.command == "preview":
            return _cmd_preview(args)
        return _cmd_normal(args, parser)
    except KeyboardInterrupt:
        _error("interrupted")
        return EXIT_SIGINT
    except Terminated:
        _error("terminated")
        return EXIT_SIGTERM
    except USER_ERRORS as exc:
        if args.debug:
            raise
        _error(str(exc))
        return EXIT_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
