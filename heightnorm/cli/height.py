"""``heightnorm height MAP``: integrate a normal map into a height map."""

from __future__ import annotations

import sys

import numpy as np

from ..maps.integrate import normal_to_height
from ..maps.normals import DEFAULT_STRENGTH, EDGES, FILTERS
from .common import note, overwrite_parent, quiet_parent
from .maps_io import output_path, read_normal_file, write_recorded

#: The normals options taken from the map's recorded settings unless given.
_RECORDED = ("strength", "filter", "edge", "convention", "invert_x", "invert_y")
#: Maps at least this large get a note first when their solve is iterative (clamp with a 5x5
#: filter: ~1.2 s at 1024^2, 5-6 s at 2048^2, 26 s at 4096^2 on 2 cores; RESULTS.md "Toolkit").
_SLOW_NOTE_PIXELS = 1024 * 1024
_DEFAULTS = dict(strength=DEFAULT_STRENGTH, filter="sobel3", edge="wrap", convention="opengl",
                 invert_x=False, invert_y=False)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "height", parents=[overwrite_parent(), quiet_parent()],
        help="integrate a normal map back into a height map",
        description="Recover the height a normal map was made from: the least-squares inverse "
                    "of 'heightnorm normal' with the same options. The options default to the "
                    "settings recorded in MAP when heightnorm made it, else to those of "
                    "'heightnorm normal'. Output: 16-bit PNG normalised to 0-1 (scale and "
                    "offset recorded in its metadata), or --bits 32 for an EXR in height "
                    "units.")
    p.add_argument("map", metavar="MAP", help="normal map file (PNG, TIFF, EXR, ...)")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="output file (default: <stem>_height.png, or .exr with --bits 32)")
    p.add_argument("-s", "--strength", type=float, default=None, metavar="S",
                   help=f"strength the map was made with (default: recorded, else "
                        f"{DEFAULT_STRENGTH:g}; try 1-2 for other tools' maps)")
    p.add_argument("--filter", choices=tuple(FILTERS), default=None,
                   help="filter the map was made with (default: recorded, else sobel3; "
                        "central for other tools' maps)")
    p.add_argument("--edge", choices=tuple(EDGES), default=None,
                   help="edge mode the map was made with (default: recorded, else wrap)")
    p.add_argument("--directx", dest="convention", action="store_const", const="directx",
                   default=None, help="the map is DirectX (Y-; default: recorded, else OpenGL)")
    p.add_argument("--invert-x", action="store_const", const=True, default=None,
                   help="the map's red (x) was negated")
    p.add_argument("--invert-y", action="store_const", const=True, default=None,
                   help="the map's green (y) was negated")
    p.add_argument("--regularization", type=float, default=None, metavar="LAMBDA",
                   help="curvature weight against quantisation noise (default: 0 for float "
                        "maps, 0.01 for 8-bit, 3e-4 for 16-bit)")
    p.add_argument("--remove-slope-bias", action="store_true",
                   help="subtract the mean slope (maps whose flat is 127, not 128)")
    p.add_argument("--bits", type=int, choices=(16, 32), default=16,
                   help="16: PNG/TIFF normalised 0-1; 32: float in height units (EXR/TIFF) "
                        "(default: %(default)s)")


def run(args) -> int:
    normals, encoding, recorded = read_normal_file(args.map)
    options = {}
    for name in _RECORDED:
        value = getattr(args, name)
        if value is None and recorded is not None and recorded.get("command") == "normal":
            value = recorded.get(name)
        options[name] = _DEFAULTS[name] if value is None else value
    pixels = normals.shape[0] * normals.shape[1]
    if (not args.quiet and pixels >= _SLOW_NOTE_PIXELS and options["edge"] == "clamp"
            and FILTERS[options["filter"]] > 1):
        note(f"{args.map}: clamp with {options['filter']} is solved iteratively (conjugate "
             f"gradients): about {1.5e-6 * pixels:.0f} s for {normals.shape[1]}x"
             f"{normals.shape[0]}; wrap, mirror or a 3x3 filter take under a second")
    height = normal_to_height(normals, float_encoding=encoding,
                              regularization=args.regularization,
                              remove_slope_bias=args.remove_slope_bias, **options)
    out = output_path(args.map, args.output, "_height", ".exr" if args.bits == 32 else ".png")
    settings = dict(options, regularization=args.regularization,
                    remove_slope_bias=args.remove_slope_bias, bits=args.bits)
    if args.bits == 32:
        image, scale, offset = height, 1.0, 0.0
    else:
        low, high = float(height.min()), float(height.max())
        scale = high - low if high > low else 1.0
        offset = low
        image = ((height.astype(np.float64) - offset) / scale).astype(np.float32)
    settings.update(scale=scale, offset=offset)
    write_recorded(out, image[:, :, None], "height", settings, bits=args.bits,
                   overwrite=args.overwrite, inputs=(args.map,))
    if not args.quiet:
        print(out)
        print(f"height = value * {scale:.6g} + {offset:.6g} (height units)", file=sys.stderr)
    return 0
