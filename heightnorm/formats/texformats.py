"""The GPU texture formats heightnorm writes, with their DDS and KTX2 codes, in one table."""

from __future__ import annotations

import os
from dataclasses import dataclass

__all__ = ["TEXTURE_CONTAINERS", "TEXTURE_FORMATS", "TextureFormat", "is_texture_path",
           "level_bytes"]

#: File extension -> texture container (what heightnorm writes and reads back).
TEXTURE_CONTAINERS = {".dds": "dds", ".ktx2": "ktx2"}


def is_texture_path(path) -> bool:
    """Whether ``path`` names a DDS or KTX2 texture (by its extension, any case).

    Examples
    --------
    >>> is_texture_path("rock_n.KTX2"), is_texture_path("rock_n.png")
    (True, False)
    """
    return os.path.splitext(os.fspath(path))[1].lower() in TEXTURE_CONTAINERS


@dataclass(frozen=True)
class TextureFormat:
    """One texture format: how its texels are stored and what DDS and KTX2 call it."""

    name: str
    dxgi: int  #: DXGI_FORMAT_* (the DDS DX10 header)
    vk: int  #: VkFormat (KTX2)
    block_bytes: int  #: bytes per 4x4 block (compressed) or per texel
    compressed: bool
    channels: int
    signed: bool
    type_size: int  #: KTX2 typeSize: 1 for blocks and 8-bit data, 2 for 16-bit
    fourcc: bytes | None = None  #: legacy DDS FourCC, where there is one

    @property
    def block_size(self) -> int:
        """Texels along each side of a block: 4 compressed, else 1."""
        return 4 if self.compressed else 1


#: Name -> format. bc5 / bc5s: x, y of a normal map (UNORM / SNORM); rg8 / rg16 the same
#: uncompressed; rgba8: x, y, z, 255; bc4 / bc4s / r8: one channel (roughness).
TEXTURE_FORMATS = {f.name: f for f in (
    TextureFormat("bc5", 83, 141, 16, True, 2, False, 1, b"ATI2"),
    TextureFormat("bc5s", 84, 142, 16, True, 2, True, 1, b"BC5S"),
    TextureFormat("bc4", 80, 139, 8, True, 1, False, 1, b"ATI1"),
    TextureFormat("bc4s", 81, 140, 8, True, 1, True, 1, b"BC4S"),
    TextureFormat("rg8", 49, 16, 2, False, 2, False, 1),
    TextureFormat("rg16", 35, 77, 4, False, 2, False, 2),
    TextureFormat("rgba8", 28, 37, 4, False, 4, False, 1),
    TextureFormat("r8", 61, 9, 1, False, 1, False, 1),
)}


def level_bytes(fmt: TextureFormat, width: int, height: int) -> int:
    """Bytes of one level: ceil(w/4) * ceil(h/4) blocks (at least one), or w * h texels.

    Examples
    --------
    >>> from heightnorm.formats.texformats import TEXTURE_FORMATS, level_bytes
    >>> level_bytes(TEXTURE_FORMATS["bc5"], 2, 1), level_bytes(TEXTURE_FORMATS["rg8"], 2, 1)
    (16, 4)
    """
    b = fmt.block_size
    return (-(-width // b)) * (-(-height // b)) * fmt.block_bytes
