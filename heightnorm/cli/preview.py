"""``heightnorm preview``: render a normal-map file on a lit quad, sphere or cube."""

from __future__ import annotations

from pathlib import Path

from ..formats.images import check_fps
from ..mesh.loading import QUAD_SPLITS, load_mesh
from ..preview import settings as preview
from ..validate import check_finite
from .common import (
    background_colour,
    device_parent,
    directx_parent,
    finite_float,
    frame_count,
    image_size,
    light_direction,
    overwrite_parent,
    quiet_parent,
)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "preview", help="render a normal map on a lit quad, sphere or cube",
        parents=[directx_parent(), overwrite_parent(), quiet_parent(), device_parent()],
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
    p.add_argument("--ao", metavar="IMAGE",
                   help="ambient-occlusion map (grey, 1 = open, e.g. from 'heightnorm maps') "
                        "multiplied into the ambient and diffuse light")
    p.add_argument("--shape", choices=preview.SHAPES, default="quad",
                   help="mesh: a camera-facing quad, a UV sphere or a cube "
                        "(default: %(default)s)")
    p.add_argument("--mesh", metavar="MODEL",
                   help="render on this mesh (OBJ, PLY, glTF/GLB with UVs) instead of --shape, "
                        "framed to its bounding sphere, with MikkTSpace tangents")
    p.add_argument("--quads", choices=QUAD_SPLITS, default="fixed",
                   help="with --mesh: how OBJ quads become triangles, 'fixed' along their 0-2 "
                        "diagonal as Blender renders them (default) or 'mikktspace' along the "
                        "shorter UV diagonal (as 'heightnorm bake --quads')")
    light = ",".join(f"{c:g}" for c in preview.DEFAULT_LIGHT)
    p.add_argument("--light", type=light_direction, default=preview.DEFAULT_LIGHT, metavar="X,Y,Z",
                   help="direction toward the light in camera space: +x right, +y up, +z toward "
                        f"the viewer (default: {light})")
    for name, what in (("yaw", "about the vertical axis (positive shows the left side)"),
                       ("pitch", "about the horizontal axis (positive shows the top)"),
                       ("roll", "about the view axis (positive is counter-clockwise)")):
        p.add_argument(f"--{name}", type=finite_float, default=0.0, metavar="DEG",
                       help=f"turn the object {what}, degrees (default: 0)")
    p.add_argument("--size", type=image_size, default=preview.DEFAULT_SIZE, metavar="WxH",
                   help="image size in pixels, width x height (default: "
                        f"{preview.DEFAULT_SIZE[0]}x{preview.DEFAULT_SIZE[1]})")
    p.add_argument("--strength", type=finite_float, default=1.0, metavar="S",
                   help="scale the map's tilt: 1 as stored, 0 flat, 2 exaggerated "
                        "(default: %(default)g)")
    p.add_argument("--ambient", type=finite_float, default=preview.DEFAULT_AMBIENT, metavar="A",
                   help="fraction of the albedo lit where the light does not reach, 0-1 "
                        "(default: %(default)g)")
    p.add_argument("--specular", type=finite_float, default=preview.DEFAULT_SPECULAR, metavar="K",
                   help="Blinn-Phong highlight intensity (default: %(default)g)")
    p.add_argument("--shininess", type=finite_float, default=preview.DEFAULT_SHININESS, metavar="N",
                   help="Blinn-Phong exponent (default: %(default)g)")
    p.add_argument("--background", type=background_colour, default=preview.DEFAULT_BACKGROUND,
                   metavar="R,G,B",
                   help="colour where the object is not, sRGB 0-255 or #rrggbb (default: "
                        f"{','.join(str(c) for c in preview.DEFAULT_BACKGROUND)})")
    p.add_argument("--compare", action="store_true",
                   help="two panels side by side: the shape lit without the normal map (left) "
                        "and with it (right)")
    p.add_argument("--frames", type=frame_count, metavar="N",
                   help="an animation of N frames with the light circling the object")
    p.add_argument("--fps", type=finite_float, default=12.0, metavar="F",
                   help="frames per second of a GIF animation (default: %(default)g)")
    p.add_argument("--png-frames", action="store_true",
                   help="write --frames as numbered images OUTPUT_000.png, ... instead of a GIF")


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



def run(args) -> int:
    from ..batch.paths import check_output_path, default_output_path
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
    check_fps("--fps", args.fps)
    for target in targets:
        for other in (source, args.albedo, args.ao):
            if other is not None:
                check_output_path(other, target, overwrite=args.overwrite)
    normal_map = read_image(source)
    if normal_map.shape[2] == 1:
        raise ValueError(f"{source}: a normal map needs 2 to 4 channels, this image has 1")
    albedo = read_image(args.albedo) if args.albedo is not None else None
    occlusion = read_image(args.ao)[..., 0] if args.ao is not None else None
    for name, image in ((source, normal_map), (args.albedo, albedo), (args.ao, occlusion)):
        if image is not None:
            check_finite(f"{name}:", image)
    images = render_preview_frames(
        normal_map, frames=args.frames or 1, compare=args.compare, albedo=albedo,
        albedo_srgb=albedo is None or albedo.dtype.kind == "u", float_encoding="packed",
        occlusion=occlusion, device=args.device,
        mesh=load_mesh(args.mesh, quads=args.quads) if args.mesh else None, **options)
    if animated_gif:
        write_animation(output, images, fps=args.fps, overwrite=args.overwrite)
    else:
        for target, image in zip(targets, images, strict=True):
            write_image(target, image, srgb=True, overwrite=args.overwrite)
    if not args.quiet:
        for target in targets:
            print(target)
    return 0
