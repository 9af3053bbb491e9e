"""Settings recorded in the image files heightnorm writes, and read back.

Every output in a format with a place for text metadata carries one string,
``heightnorm {"command": ..., "version": ..., ...}`` (compact JSON, sorted keys), in the
``ImageDescription`` attribute of OpenImageIO: a PNG text chunk ("Description"), the TIFF
ImageDescription tag, an EXR string attribute. It holds the version and the settings that made
the file, never paths or times, so the same settings give the same bytes. DDS and the 8-bit
formats without text (BMP, GIF) get nothing.
"""

from __future__ import annotations

import json
import os

from .texformats import is_texture_path

__all__ = ["METADATA_ATTRIBUTE", "read_settings", "settings_metadata"]

#: OpenImageIO attribute that carries the settings.
METADATA_ATTRIBUTE = "ImageDescription"
_PREFIX = "heightnorm "


def _plain(value):
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return value  # JSON keeps 8.0 as 8.0
    return value


def settings_metadata(command: str, settings: dict) -> dict[str, str]:
    """The metadata attributes (for ``write_image(..., metadata=...)``) recording ``settings``.

    Parameters
    ----------
    command : str
        The command or function that made the file ("normal", "height", ...).
    settings : dict
        JSON-serialisable option values (no paths, no times).

    Examples
    --------
    >>> settings_metadata("normal", {"strength": 8.0, "filter": "sobel3"})["ImageDescription"]
    ... # doctest: +ELLIPSIS
    'heightnorm {"command":"normal","filter":"sobel3","strength":8.0,"version":"..."}'
    """
    from .. import __version__
    record = {k: _plain(v) for k, v in settings.items()}
    record.update(command=command, version=__version__)
    text = json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False)
    # OpenImageIO stamps TIFF and EXR files with the time unless DateTime is set; empty: none.
    return {METADATA_ATTRIBUTE: _PREFIX + text, "DateTime": ""}


def parse_settings(text: str | None) -> dict | None:
    """The settings dict in a metadata string, or None if it is not heightnorm's."""
    if not text or not text.startswith(_PREFIX):
        return None
    try:
        record = json.loads(text[len(_PREFIX):])
    except ValueError:
        return None
    return record if isinstance(record, dict) else None


def read_settings(path) -> dict | None:
    """The settings recorded in an image file by heightnorm, or None when it has none.

    Raises
    ------
    FileNotFoundError, OSError
        Missing or unreadable file (the message names it).

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "n.png")
    >>> heightnorm.write_image(path, np.zeros((2, 2, 3), np.uint8),
    ...                        metadata=settings_metadata("normal", {"bits": 8}))
    >>> read_settings(path)["bits"]
    8
    """
    import OpenImageIO as oiio
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if is_texture_path(path):
        return None  # GPU textures carry no recorded settings
    image = oiio.ImageInput.open(path)
    if image is None:
        raise OSError(f"{path}: not a readable image ({oiio.geterror().strip()})")
    try:
        return parse_settings(image.spec().get_string_attribute(METADATA_ATTRIBUTE))
    finally:
        image.close()
