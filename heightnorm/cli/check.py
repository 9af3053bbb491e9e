"""``heightnorm check MAP...``: one line per normal map about what it is."""

from __future__ import annotations

import numpy as np

from ..maps.convention import detect_convention
from ..maps.convert import decode_normals
from .common import error
from .maps_io import read_normal_file

#: A seam counts as continuous while its mean jump is at most this many times the mean step
#: between neighbouring interior rows and columns.
SEAM_RATIO = 2.0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "check", help="inspect normal maps: convention, unit length, flat value, tiling, "
                      "recorded settings",
        description="Print one line per MAP: the detected convention (OpenGL or DirectX, from "
                    "the curl of the map) and its confidence, whether the vectors are unit "
                    "length and how far off, the value that stores a flat normal, whether it "
                    "tiles (edge continuity), and the settings heightnorm recorded in it.")
    p.add_argument("maps", nargs="+", metavar="MAP", help="normal map files")


def _levels(image: np.ndarray) -> float:
    return {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(image.dtype, 0.0)


def _flat_value(image: np.ndarray, vectors: np.ndarray) -> str:
    levels = _levels(image)
    step = 2.0 / levels if levels else 1e-4  # one level in [-1, 1] units
    near = (np.abs(vectors[..., 0]) < step) & (np.abs(vectors[..., 1]) < step)
    if not near.any():
        return "flat: none"
    pixels = image[..., :3][near]
    values, counts = np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0,
                               return_counts=True)
    mode = values[np.argmax(counts)]
    text = ",".join(f"{v:g}" if image.dtype.kind == "f" else str(int(v)) for v in mode)
    note = ""
    if image.dtype == np.uint8 and tuple(mode[:2]) == (127, 127):
        note = " (truncated: tilts flat texels; heightnorm rounds to 128)"
    return f"flat {text}{note}"


def _tiling(vectors: np.ndarray) -> str:
    v = vectors[..., :2].astype(np.float64)
    interior = np.concatenate([np.abs(np.diff(v, axis=0)).ravel(),
                               np.abs(np.diff(v, axis=1)).ravel()]).mean()
    seam = np.concatenate([np.abs(v[0] - v[-1]).ravel(), np.abs(v[:, 0] - v[:, -1]).ravel()])
    ratio = seam.mean() / interior if interior > 0 else (0.0 if seam.mean() == 0 else np.inf)
    word = "tiles" if ratio <= SEAM_RATIO else "does not tile"
    return f"{word} (seam {ratio:.1f}x interior)"


def describe(path) -> str:
    """The one-line report for one file."""
    image, encoding, settings = read_normal_file(path)
    guess = detect_convention(image, float_encoding=encoding)
    convention = f"{guess.convention or 'unknown'} (confidence {guess.confidence:.2f})"
    vectors = decode_normals(image, float_encoding=encoding)
    length = np.sqrt(np.sum(vectors.astype(np.float64) ** 2, axis=2))
    off = np.abs(length - 1.0)
    levels = _levels(image)
    tolerance = 4.0 / levels if levels else 1e-3  # rounding moves a length by ~1.7 levels
    unit = ("unit length" if off.max() <= tolerance else "not unit length") + \
        f" (max {off.max():.2%} off, mean {off.mean():.2%})"
    parts = [convention, unit, _flat_value(image, vectors), _tiling(vectors)]
    if settings:
        shown = {k: v for k, v in settings.items() if k not in ("command", "version")}
        parts.append(f"made by heightnorm {settings.get('version', '?')} "
                     f"{settings.get('command', '?')}: "
                     + " ".join(f"{k}={v}" for k, v in sorted(shown.items())))
    else:
        parts.append("no heightnorm settings")
    return f"{path}: " + "; ".join(parts)


def run(args) -> int:
    failed = 0
    for path in args.maps:
        try:
            print(describe(path), flush=True)
        except (ValueError, TypeError, OSError) as exc:
            if len(args.maps) == 1:
                raise
            error(str(exc))
            failed += 1
    return 1 if failed else 0
