"""Render the README's material-set picture into docs/maps_brick.png.

    python docs/make_maps_pictures.py

The set ``heightnorm maps examples/brick.png`` makes with its defaults (strength 8, AO radius 64
with 16 directions, curvature scale 1) plus the cavity map, as 160-pixel crops side by side
(4-pixel white gaps): the photo, the normal map, the height, the AO, the curvature, the cavity,
and the preview sphere lit from the upper left with the photo as albedo and the AO applied.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import heightnorm as hn

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
GAP = 4
CROP = 160
CURVATURE_SCALE = 1.0  # heightnorm maps' default --curvature-scale


def grey_to_rgb(a: np.ndarray) -> np.ndarray:
    a = a[..., 0] if a.ndim == 3 else a
    return np.repeat(a[..., None], 3, axis=2)


def to_u8(values: np.ndarray) -> np.ndarray:
    return np.round(np.clip(values, 0, 1) * 255).astype(np.uint8)


def main() -> None:
    image = hn.read_image(EXAMPLES / "brick.png")
    height = hn.height_from_image(image)
    normals = hn.pack_normals(hn.height_to_normal(height))
    ao = hn.ambient_occlusion(height)
    curvature = hn.curvature(height)
    cavity = hn.cavity(height)
    sphere = hn.render_preview(normals, albedo=image, shape="sphere", size=(CROP, CROP),
                               occlusion=ao)
    y, x = 64, 64
    tiles = [grey_to_rgb(image)[y:y + CROP, x:x + CROP], normals[y:y + CROP, x:x + CROP]]
    for values in (height, ao, 0.5 + CURVATURE_SCALE * curvature, cavity):
        tiles.append(grey_to_rgb(to_u8(values[y:y + CROP, x:x + CROP])))
    tiles.append(sphere)
    gap = np.full((CROP, GAP, 3), 255, np.uint8)
    parts = []
    for tile in tiles:
        parts += [tile, gap]
    hn.write_image(HERE / "maps_brick.png", np.concatenate(parts[:-1], axis=1), overwrite=True,
                   png_compression=9)


if __name__ == "__main__":
    main()
