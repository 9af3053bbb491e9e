"""``heightnorm convert MAP... --to directx``: change convention, renormalise, change depth."""

from __future__ import annotations

from ..maps.convert import change_bits, flip_green, rebuild_z, renormalize
from ..maps.normals import CONVENTIONS
from .common import error, overwrite_parent, quiet_parent
from .maps_io import output_path, read_normal_file, write_recorded


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "convert", parents=[overwrite_parent(), quiet_parent()],
        help="convert normal maps between OpenGL and DirectX, renormalise, change bit depth",
        description="Convert each MAP: flip green when --from and --to differ (the input is "
                    "taken as OpenGL unless --from says otherwise), rebuild z of two-channel "
                    "maps, renormalise, and store at --bits. Written as '<stem>_<to>.png' "
                    "(or '<stem>_converted.png' without --to) beside the input unless -o.")
    p.add_argument("maps", nargs="+", metavar="MAP", help="normal map files")
    p.add_argument("-o", "--output", metavar="OUT", help="output file (one MAP only)")
    p.add_argument("--to", choices=CONVENTIONS, default=None,
                   help="convention of the output (default: keep)")
    p.add_argument("--from", dest="source", choices=CONVENTIONS, default="opengl",
                   help="convention of the inputs (default: %(default)s)")
    p.add_argument("--renormalize", action="store_true",
                   help="scale every vector to unit length")
    p.add_argument("--bits", type=int, choices=(8, 16, 32), default=None,
                   help="bit depth of the output: 8, 16, or 32 (packed float, EXR/TIFF) "
                        "(default: the input's)")


def _convert_one(args, path) -> str:
    image, encoding, _ = read_normal_file(path)
    flip = args.to is not None and args.to != args.source
    converted = image
    if image.shape[2] == 2:
        converted = rebuild_z(converted, float_encoding=encoding)
    if flip:
        converted = flip_green(converted, float_encoding=encoding)
    if args.renormalize or args.bits is not None:
        converted = renormalize(converted, float_encoding=encoding) if args.bits is None \
            else change_bits(converted, bits=args.bits, float_encoding=encoding)
    bits = args.bits
    out_encoding = "packed" if bits is not None else encoding
    suffix = f"_{args.to}" if args.to else "_converted"
    ext = ".exr" if converted.dtype.kind == "f" and (args.output is None) else ".png"
    out = output_path(path, args.output, suffix, ext)
    settings = dict(convention=args.to or args.source, renormalize=args.renormalize,
                    bits=bits)
    if converted.dtype.kind == "f":
        settings["float_encoding"] = out_encoding
    write_recorded(out, converted, "convert", settings, bits=bits, overwrite=args.overwrite,
                   inputs=(path,))
    return str(out)


def run(args) -> int:
    if args.output and len(args.maps) != 1:
        raise ValueError("-o/--output takes exactly one MAP")
    failed = 0
    for path in args.maps:
        try:
            out = _convert_one(args, path)
        except (ValueError, TypeError, OSError) as exc:
            if len(args.maps) == 1:
                raise
            error(str(exc))
            failed += 1
            continue
        if not args.quiet:
            print(out)
    return 1 if failed else 0
