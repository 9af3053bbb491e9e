"""``heightnorm texture MAP -o OUT.dds|.ktx2``: an existing normal map as a GPU texture."""

from __future__ import annotations

from pathlib import Path

from .common import device_parent, overwrite_parent, quiet_parent
from .texture_options import add_texture_options, texture_settings


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "texture", parents=[device_parent(), overwrite_parent(), quiet_parent()],
        help="turn a normal map into a BC5 DDS/KTX2 texture with renormalised mipmaps",
        description="Write the tangent-space normal map MAP (an 8/16-bit or float image, "
                    "packed as (n + 1) / 2; two-channel maps get z rebuilt) as a GPU texture: "
                    "BC5 with a full mip chain of renormalised normals by default, DDS (DX10 "
                    "header) or KTX2 by OUTPUT's extension. The map's convention (OpenGL or "
                    "DirectX) is kept unless --flip-green.")
    p.add_argument("normal_map", metavar="MAP", help="normal-map image file")
    p.add_argument("-o", "--output", metavar="OUTPUT", required=True,
                   help="output texture, .dds or .ktx2")
    p.add_argument("--flip-green", action="store_true",
                   help="negate y (OpenGL <-> DirectX, green up <-> green down)")
    p.add_argument("--edge", choices=("wrap", "clamp"), default="wrap",
                   help="edge rule of the mip filter: wrap for tiling maps (default: "
                        "%(default)s)")
    add_texture_options(p)


def run(args) -> int:
    import numpy as np

    from ..batch.files import check_output_path
    from ..formats.images import read_image
    from ..maps.pack import unpack_normals
    from ..texture.write import write_texture_set

    output = Path(args.output)
    if output.suffix.lower() not in (".dds", ".ktx2"):
        raise ValueError(f"{output}: the output of 'texture' is a .dds or .ktx2 file")
    texture = texture_settings(args, [output])
    check_output_path(args.normal_map, output, overwrite=args.overwrite)
    image = read_image(args.normal_map)
    if image.shape[2] == 1:
        raise ValueError(f"{args.normal_map}: a normal map needs 2 to 4 channels, this image "
                         f"has 1")
    if image.dtype.kind == "f" and not np.isfinite(image).all():
        raise ValueError(f"{args.normal_map}: contains NaN or infinite values")
    normals = unpack_normals(image[..., :3] if image.shape[2] >= 3 else image)
    if args.flip_green:
        normals[..., 1] *= -1
    written = write_texture_set(output, normals, overwrite=args.overwrite, device=args.device,
                                edge=args.edge, **texture)
    if not args.quiet:
        for path in written:
            print(path)
    return 0
