"""Render the before/after pictures of the README's detail guide into docs/.

    python docs/make_detail_pictures.py

Each picture is square crops side by side, separated by a 4-pixel white gap, of the normal maps
(OpenGL, 8-bit) that the settings named in the README give: 224-pixel crops of the brick photo,
the whole 256-pixel height map, and 128-pixel crops of the gravel photo shown at 2x (pixels
repeated), which keeps the noisy maps' PNGs under 150 KB. The brick photo's two maps are also
rendered by the lighting preview (a quad lit from the upper left, the photo as albedo).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import heightnorm as hn

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
GAP = 4


def grey_to_rgb(a: np.ndarray) -> np.ndarray:
    a = a[..., 0] if a.ndim == 3 else a
    return np.repeat(a[..., None], 3, axis=2)


def side_by_side(*tiles: np.ndarray) -> np.ndarray:
    h = tiles[0].shape[0]
    gap = np.full((h, GAP, 3), 255, np.uint8)
    parts = []
    for tile in tiles:
        parts += [tile, gap]
    return np.concatenate(parts[:-1], axis=1)


def crop(a: np.ndarray, y: int, x: int, size: int = 224) -> np.ndarray:
    return a[y:y + size, x:x + size]


def zoom2(a: np.ndarray) -> np.ndarray:
    return np.repeat(np.repeat(a, 2, axis=0), 2, axis=1)


def photo_picture() -> None:
    """A brick photo: defaults vs the photo settings."""
    image = hn.read_image(EXAMPLES / "brick.png")
    plain = hn.normal_map(image)
    tuned = hn.normal_map(image, invert=True, srgb=True, flatten=32.0, blur=1.0,
                          detail=(0.5, 1.0, 1.5, 2.0), strength=6.0)
    y, x = 128, 128
    picture = side_by_side(grey_to_rgb(crop(image, y, x)), crop(plain, y, x), crop(tuned, y, x))
    hn.write_image(HERE / "detail_photo.png", picture, overwrite=True, png_compression=9)
    lit = [hn.render_preview(crop(m, y, x), albedo=crop(image, y, x), size=(224, 224),
                             light=(-1.0, 1.0, 0.8)) for m in (plain, tuned)]
    flat = hn.render_preview(None, albedo=crop(image, y, x), size=(224, 224),
                             light=(-1.0, 1.0, 0.8))
    hn.write_image(HERE / "detail_photo_preview.png", side_by_side(flat, *lit), overwrite=True,
                   srgb=True, png_compression=9)


def noise_picture() -> None:
    """The gravel photo with camera-like noise: blur 0, 1, 2."""
    image = hn.read_image(EXAMPLES / "gravel.png")[..., 0].astype(np.float64)
    noisy = np.clip(image + np.random.default_rng(7).normal(0, 8, image.shape), 0, 255)
    noisy = np.round(noisy).astype(np.uint8)
    y, x = 128, 128
    picture = side_by_side(*(zoom2(crop(hn.normal_map(noisy, blur=sigma), y, x, 128))
                             for sigma in (0.0, 1.0, 2.0)))
    hn.write_image(HERE / "detail_blur.png", picture, overwrite=True, png_compression=9)


def bands_picture() -> None:
    """The gravel photo: plain, large shapes favoured, fine detail favoured."""
    image = hn.read_image(EXAMPLES / "gravel.png")
    y, x = 160, 160
    tiles = [zoom2(crop(hn.normal_map(image, blur=0.7, detail=weights), y, x, 128))
             for weights in (None, (0.25, 0.5, 1.0, 2.0), (2.0, 1.5, 1.0, 0.5))]
    hn.write_image(HERE / "detail_bands.png", side_by_side(*tiles), overwrite=True,
                   png_compression=9)


def height_map_picture() -> None:
    """An 8-bit height map of gentle hills: the staircase's stripes vs --dequantize."""
    n = 256
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float64)
    hills = (0.5 + 0.18 * np.sin(2 * np.pi * cols / 256) * np.cos(2 * np.pi * rows / 192)
             + 0.06 * np.exp(-((cols - 150) ** 2 + (rows - 100) ** 2) / (2 * 30.0 ** 2)))
    image = np.round(hills * 255).astype(np.uint8)
    picture = side_by_side(grey_to_rgb(image),
                           hn.normal_map(image, strength=60, edge="clamp"),
                           hn.normal_map(image, strength=60, edge="clamp", dequantize=True))
    hn.write_image(HERE / "detail_dequantize.png", picture, overwrite=True, png_compression=9)


if __name__ == "__main__":
    photo_picture()
    noise_picture()
    bands_picture()
    height_map_picture()
    for path in sorted(HERE.glob("detail_*.png")):
        print(path.name, path.stat().st_size // 1024, "KiB")
