"""What the toolkit commands (height, blend, convert, check) share: reading a normal map file
with its encoding, naming outputs, writing with recorded settings."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..formats.images import read_image, write_image
from ..formats.metadata import read_settings, settings_metadata


def read_normal_file(path) -> tuple[np.ndarray, str, dict | None]:
    """(map, float_encoding, recorded settings or None) of a normal map file.

    Float files are packed [0, 1] values when heightnorm recorded ``bits`` 32 for them (what
    ``--bits 32`` writes), else judged by their range: any negative value means unit vectors.
    """
    image = read_image(path)
    name = os.fspath(path)
    if image.shape[2] not in (2, 3, 4):
        raise ValueError(f"{name}: a normal map needs 2 to 4 channels, not {image.shape[2]}")
    settings = read_settings(path)
    encoding = "packed"
    if image.dtype.kind == "f":
        image = image.astype(np.float32)
        if settings is not None and "float_encoding" in settings:
            encoding = settings["float_encoding"]
        elif settings is not None and settings.get("bits") == 32:
            encoding = "packed"
        else:
            encoding = "unit" if float(image.min()) < 0 else "packed"
    return image, encoding, settings


def output_path(input_path, output, suffix: str, extension: str) -> Path:
    """``output`` if given, else ``<stem><suffix><extension>`` beside the input."""
    if output:
        return Path(output)
    inp = Path(input_path)
    return inp.with_name(inp.stem + suffix + extension)


def check_not_input(output: Path, *inputs) -> None:
    for inp in inputs:
        if os.path.exists(output) and os.path.samefile(output, inp):
            raise ValueError(f"{output}: is an input; choose another output name")


def write_recorded(path: Path, array: np.ndarray, command: str, settings: dict, *,
                   bits: int | None, overwrite: bool, inputs=()) -> None:
    """Write ``array`` with ``settings`` recorded (atomically; never over an input)."""
    check_not_input(path, *inputs)
    write_image(path, array, bits=bits, overwrite=overwrite,
                metadata=settings_metadata(command, settings))
