"""Texture output options (``--texture``, ``--no-mipmaps``, ``--roughness`` ...) for any command
that writes normal maps, and the checks that go with them.

A command adds them with :func:`add_texture_options`; before it names or writes outputs it calls
:func:`texture_settings` (which refuses ``--bits`` with a block-compressed output, in one line)
and passes the result to :func:`heightnorm.batch.files.convert_file` as ``texture=``. Outputs
ending in .dds or .ktx2 are then written by :func:`heightnorm.write_texture`.
"""

from __future__ import annotations

import argparse
import math

from ..texture.bc import BC_QUALITIES, DEFAULT_BC_QUALITY
from ..texture.mips import MIP_FILTERS
from ..texture.roughness import ROUGHNESS_METHODS
from ..texture.write import NORMAL_TEXTURES, TEXTURE_EXTENSIONS

__all__ = ["add_texture_options", "texture_settings"]

_BLOCK_COMPRESSED = ("bc5", "bc5s")


def roughness_value(text: str):
    """A number in [0, 1], else the name of a roughness image."""
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value) or not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a roughness 0-1 or an image file, not "
                                         f"{text!r}")
    return value


def add_texture_options(parser: argparse.ArgumentParser) -> None:
    """Add the texture options to ``parser`` (an argument group "texture (.dds, .ktx2)")."""
    g = parser.add_argument_group(
        "texture (.dds, .ktx2 outputs)",
        "An output ending in .dds or .ktx2 is a GPU texture: BC5 (x in red, y in green; engines "
        "rebuild z) with a full mip chain of renormalised normals. Normal maps are linear data: "
        "import them with sRGB off.")
    g.add_argument("--texture", choices=NORMAL_TEXTURES, default="bc5",
                   help="texture format: bc5 (UNORM), bc5s (SNORM), rg8 / rg16 (uncompressed "
                        "x, y), rgba8 (x, y, z) (default: %(default)s)")
    g.add_argument("--no-mipmaps", dest="mipmaps", action="store_false",
                   help="write the base level only (default: the full chain to 1x1)")
    g.add_argument("--mip-filter", choices=MIP_FILTERS, default="box",
                   help="mip filter: box (2x2 mean of unit vectors) or kaiser (sharper); "
                        "each level is renormalised (default: %(default)s)")
    g.add_argument("--mip-edge", choices=("wrap", "clamp"), default=None,
                   help="edge rule of the mip filter (default: the --edge of the normals, "
                        "wrap for 'texture')")
    g.add_argument("--bc-quality", choices=tuple(BC_QUALITIES), default=DEFAULT_BC_QUALITY,
                   help="BC encoder effort: fast, normal (within ~2%% of the best possible "
                        "error) or high (default: %(default)s)")
    g.add_argument("--legacy-dds", action="store_true",
                   help="DDS with the old FourCC header (ATI2 for BC5) instead of DX10")
    g.add_argument("--zstd", action="store_true",
                   help="KTX2 with Zstd supercompression (needs the zstandard package)")
    g.add_argument("--roughness", type=roughness_value, metavar="R|FILE",
                   help="also write roughness mips (BC4): base perceptual roughness R (0-1) or "
                        "a roughness image, widened at each level by the normals' spread")
    g.add_argument("--roughness-method", choices=ROUGHNESS_METHODS, default="vmf",
                   help="vmf (Filament's prefilter) or toksvig (default: %(default)s)")
    g.add_argument("--roughness-out", metavar="FILE",
                   help="the roughness texture (.dds or .ktx2; default: beside the output, "
                        "'<output stem>_roughness' with its extension)")


def texture_settings(args, outputs=None) -> dict:
    """Check the texture options of parsed ``args`` and return ``convert_file``'s ``texture=``.

    ``outputs``: the output paths (or extensions) that will be written, to refuse ``--bits``
    with a block-compressed texture and ``--roughness-out`` with several outputs.
    """
    from pathlib import Path
    line = getattr(args, "command_line", None)
    if line is not None:  # as main() parsed it: was --bits typed?
        bits_given = any(a == "--bits" or a.startswith("--bits=") for a in line)
    else:
        bits_given = getattr(args, "bits", 8) != 8
    fmt = getattr(args, "format", None)
    suffixes = {Path(str(o)).suffix.lower() for o in (outputs or [])}
    if fmt in ("dds", "ktx2"):
        suffixes.add("." + fmt)
    textures = suffixes & set(TEXTURE_EXTENSIONS)
    if textures and bits_given and args.texture in _BLOCK_COMPRESSED:
        raise ValueError(f"--bits: a {args.texture.upper()} texture stores 8 bits per channel "
                         f"block-compressed; leave --bits out or use --texture rg16")
    if textures and getattr(args, "alpha", "none") != "none":
        raise ValueError("--alpha: .dds/.ktx2 textures store the normal only (x, y)")
    if outputs and not textures and args.roughness is not None:
        raise ValueError("--roughness: roughness mips are written beside .dds/.ktx2 outputs; "
                         "name the output .dds or .ktx2 (or --format dds)")
    if textures and getattr(args, "preview", None) is not None:
        raise ValueError("--preview: renders .png/.exr/.tif outputs, not .dds/.ktx2 textures; "
                         "run 'heightnorm preview' on a PNG of the map")
    if args.roughness_out is not None and outputs is not None and len(outputs) > 1:
        raise ValueError("--roughness-out: takes one output; with several, each roughness "
                         "texture is named '<output stem>_roughness'")
    if args.roughness_out is not None and args.roughness is None:
        raise ValueError("--roughness-out: needs --roughness R|FILE")
    if isinstance(args.roughness, str) and not Path(args.roughness).is_file():
        raise FileNotFoundError(f"{args.roughness}: no such file (--roughness)")
    return dict(texture=args.texture, mipmaps=args.mipmaps, mip_filter=args.mip_filter,
                mip_edge=args.mip_edge, quality=args.bc_quality, legacy_dds=args.legacy_dds,
                zstd=args.zstd, roughness=args.roughness,
                roughness_method=args.roughness_method, roughness_out=args.roughness_out)
