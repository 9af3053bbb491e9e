"""Render docs/jpeg_chroma.png, the picture of docs/formats.md, and print its table's numbers.

    python docs/make_jpeg_pictures.py

The sample's normal map (examples/gravel.png, the defaults) is written as JPEG at quality 98 with
4:2:0 chroma (OpenImageIO's default) and with 4:4:4 (what heightnorm writes) and read back. The
picture shows, for a 128-pixel crop at 2x (pixels repeated), the map as stored by each, then each
one's angular error against the exact float normals as grey (white = 10 degrees or more).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

import heightnorm as hn

HERE = Path(__file__).resolve().parent
SAMPLE = HERE.parent / "examples" / "gravel.png"
GAP = 4
WHITE_DEGREES = 10.0


def angles_degrees(packed: np.ndarray, exact: np.ndarray) -> np.ndarray:
    unit = packed[..., :3].astype(np.float64) / 255 * 2 - 1
    unit /= np.linalg.norm(unit, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((unit * exact).sum(axis=-1), -1, 1)))


def write_jpeg(path: str, packed: np.ndarray, quality: int, subsampling: str) -> None:
    spec = oiio.ImageSpec(packed.shape[1], packed.shape[0], 3, "uint8")
    spec.attribute("oiio:ColorSpace", "Raw")
    spec.attribute("Compression", f"jpeg:{quality}")
    spec.attribute("jpeg:subsampling", subsampling)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or not out.write_image(packed) or not out.close():
        raise OSError(f"{path}: {oiio.geterror()}")


def zoom2(a: np.ndarray) -> np.ndarray:
    return np.repeat(np.repeat(a, 2, axis=0), 2, axis=1)


def main() -> None:
    image = hn.read_image(SAMPLE)
    packed = hn.normal_map(image)
    exact = hn.height_to_normal(hn.height_from_image(image)).astype(np.float64)
    folder = tempfile.mkdtemp()
    png = os.path.join(folder, "n.png")
    hn.write_image(png, packed)
    rows = [("8-bit PNG", png)]
    for quality, subsampling in ((98, "4:2:0"), (95, "4:4:4"), (97, "4:4:4"), (98, "4:4:4"),
                                 (99, "4:4:4"), (100, "4:4:4")):
        path = os.path.join(folder, f"q{quality}_{subsampling.replace(':', '')}.jpg")
        write_jpeg(path, packed, quality, subsampling)
        rows.append((f"JPEG {quality} {subsampling}", path))
    print(f"{'file':18s} {'mean':>6s} {'p99':>6s} {'max':>6s} {'KB':>6s}")
    stored = {}
    for name, path in rows:
        got = hn.read_image(path)
        stored[name] = got
        error = angles_degrees(got, exact)
        print(f"{name:18s} {error.mean():6.2f} {np.percentile(error, 99):6.2f} "
              f"{error.max():6.2f} {os.path.getsize(path) / 1000:6.0f}")
    y, x, size = 192, 192, 128
    tiles = []
    for name in ("JPEG 98 4:2:0", "JPEG 98 4:4:4"):
        tiles.append(zoom2(stored[name][y:y + size, x:x + size, :3]))
    for name in ("JPEG 98 4:2:0", "JPEG 98 4:4:4"):
        error = angles_degrees(stored[name], exact)[y:y + size, x:x + size]
        grey = np.clip(error / WHITE_DEGREES * 255 + 0.5, 0, 255).astype(np.uint8)
        tiles.append(zoom2(np.repeat(grey[..., None], 3, axis=2)))
    gap = np.full((2 * size, GAP, 3), 255, np.uint8)
    parts = []
    for tile in tiles:
        parts += [tile, gap]
    hn.write_image(HERE / "jpeg_chroma.png", np.concatenate(parts[:-1], axis=1), overwrite=True,
                   png_compression=9)


if __name__ == "__main__":
    main()
