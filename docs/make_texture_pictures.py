"""Render the picture of the README's "Into engines" section into docs/.

    python docs/make_texture_pictures.py

docs/textures_mips.png: the gravel sample's normal map written as BC5 with a full mip chain
(`heightnorm normal examples/gravel.png -o gravel.dds --roughness 0.3`), levels 0 to 5 decoded
from the file (z rebuilt, shown as an OpenGL normal map) on the top row, and the BC4 roughness
texture's levels below (black 0, white 1): the smaller the level, the more the normals' spread
widens the roughness. Each level is a 96-pixel crop at the same place, its pixels repeated to 96.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import heightnorm as hn
from heightnorm.formats.dds import read_dds

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
TILE, GAP, LEVELS = 96, 4, 6


def tile_of(level: np.ndarray, k: int) -> np.ndarray:
    crop = level[: max(1, TILE >> k), : max(1, TILE >> k)]
    reps = TILE // crop.shape[0]
    return np.repeat(np.repeat(crop, reps, axis=0), reps, axis=1)[:TILE, :TILE]


def main() -> None:
    image = hn.read_image(EXAMPLES / "gravel.png")
    normals = hn.height_to_normal(hn.height_from_image(image))
    with tempfile.TemporaryDirectory() as folder:
        nrm, rgh = Path(folder) / "gravel.dds", Path(folder) / "gravel_roughness.dds"
        hn.write_texture(nrm, normals)
        hn.write_roughness_texture(rgh, normals, 0.3)
        info, rinfo = read_dds(nrm.read_bytes()), read_dds(rgh.read_bytes())
    h, w = normals.shape[:2]
    top, bottom = [], []
    for k in range(LEVELS):
        lh, lw = max(1, h >> k), max(1, w >> k)
        xy = hn.decode_bc5(info["levels"][k], lw, lh)
        packed = hn.pack_normals(hn.unpack_normals(xy))
        rough = hn.decode_bc4(rinfo["levels"][k], lw, lh)
        top.append(tile_of(packed, k))
        bottom.append(np.repeat(tile_of(rough, k)[..., None], 3, axis=2))
    rows = []
    for row in (top, bottom):
        parts = []
        for t in row:
            parts += [t, np.full((TILE, GAP, 3), 255, np.uint8)]
        rows.append(np.concatenate(parts[:-1], axis=1))
    picture = np.concatenate([rows[0], np.full((GAP, rows[0].shape[1], 3), 255, np.uint8),
                              rows[1]], axis=0)
    hn.write_image(HERE / "textures_mips.png", picture, srgb=True, overwrite=True,
                   png_compression=9)


if __name__ == "__main__":
    main()
