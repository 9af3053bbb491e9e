"""Render the README's toolkit pictures into docs/ and print what ``heightnorm check`` says.

    python docs/make_toolkit_pictures.py

- ``toolkit_height.png``: a 160-pixel height (a crop of examples/gravel.png), its 8-bit normal
  map (sobel3, wrap, strength 8), and the height normal_to_height recovers from that map,
  each height stretched to its own 0-255 range.
- ``toolkit_blend.png``: a base map (large bumps), a detail map (fine fBm), and their RNM blend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import heightnorm as hn

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
GAP = 4


def grey(h: np.ndarray) -> np.ndarray:
    v = (h - h.min()) / max(float(np.ptp(h)), 1e-12)
    return np.repeat(np.round(v * 255).astype(np.uint8)[..., None], 3, axis=2)


def side_by_side(*tiles: np.ndarray) -> np.ndarray:
    height = tiles[0].shape[0]
    gap = np.full((height, GAP, 3), 255, np.uint8)
    parts = []
    for tile in tiles:
        parts += [tile, gap]
    return np.concatenate(parts[:-1], axis=1)


def fbm(n: int, seed: int, beta: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    f = np.hypot(np.fft.fftfreq(n)[:, None], np.fft.fftfreq(n)[None, :])
    f[0, 0] = 1.0
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / f ** (beta / 2 + 1)
    spec[0, 0] = 0
    h = np.fft.ifft2(spec).real
    return ((h - h.min()) / np.ptp(h)).astype(np.float32)


def main() -> None:
    gravel = hn.read_image(EXAMPLES / "gravel.png")[:160, :160, 0] / np.float32(255)
    normals = hn.normal_map(gravel)
    back = hn.normal_to_height(normals)
    hn.write_image(HERE / "toolkit_height.png",
                   side_by_side(grey(gravel), normals, grey(back)), overwrite=True,
                   png_compression=9)
    rms = np.sqrt(np.mean((back - (gravel - gravel.mean())) ** 2)) / np.ptp(gravel)
    print(f"toolkit_height.png: RMS error {rms:.2%} of the height range")

    y, x = np.mgrid[0:160, 0:160] * (2 * np.pi / 160)
    base = hn.normal_map((0.5 + 0.25 * np.sin(2 * x) * np.sin(2 * y)).astype(np.float32),
                         strength=40)
    detail = hn.normal_map(fbm(160, 3, 1.6), strength=6)
    blended = hn.blend_normals(base, detail, method="rnm")
    hn.write_image(HERE / "toolkit_blend.png", side_by_side(base, detail, blended),
                   overwrite=True, png_compression=9)
    print("toolkit_blend.png")


if __name__ == "__main__":
    main()
