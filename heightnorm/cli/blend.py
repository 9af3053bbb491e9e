"""``heightnorm blend BASE DETAIL -o OUT``: layer a detail normal map over a base map."""

from __future__ import annotations

from ..maps.blend import BLEND_METHODS, blend_normals
from .common import device_parent, overwrite_parent, quiet_parent
from .maps_io import read_normal_file, write_recorded


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "blend", parents=[device_parent(), overwrite_parent(), quiet_parent()],
        help="blend a detail normal map over a base normal map",
        description="Layer DETAIL over BASE (same size, same convention). Methods: rnm "
                    "(Reoriented Normal Mapping, Unreal), whiteout (Unity), udn, pd (partial "
                    "derivatives: the normals of the summed heights), linear (naive average). "
                    "The output has the base's bit depth.")
    p.add_argument("base", metavar="BASE", help="base normal map")
    p.add_argument("detail", metavar="DETAIL", help="detail normal map")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output file")
    p.add_argument("--method", choices=BLEND_METHODS, default="rnm",
                   help="blend formula (default: %(default)s)")
    p.add_argument("--detail-strength", type=float, default=1.0, metavar="T",
                   help="gain on the detail's slopes: 0 leaves the base, 2 doubles the detail "
                        "(default: %(default)g)")


def run(args) -> int:
    base, base_encoding, _ = read_normal_file(args.base)
    detail, detail_encoding, _ = read_normal_file(args.detail)
    if detail.dtype.kind == "f" and detail_encoding != base_encoding:
        detail = detail * 2.0 - 1.0 if detail_encoding == "packed" else (detail + 1.0) * 0.5
    try:
        out = blend_normals(base, detail, method=args.method,
                            detail_strength=args.detail_strength,
                            float_encoding=base_encoding, device=args.device)
    except ValueError as exc:
        raise ValueError(f"{args.base}, {args.detail}: {exc}") from None
    settings = dict(method=args.method, detail_strength=args.detail_strength)
    if out.dtype.kind == "f":
        settings["float_encoding"] = base_encoding
    write_recorded(args.output, out, "blend", settings, bits=None, overwrite=args.overwrite,
                   inputs=(args.base, args.detail))
    if not args.quiet:
        print(args.output)
    return 0
