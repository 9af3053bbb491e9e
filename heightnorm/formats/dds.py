"""DDS files: the DX10 header (DXGI formats) or, on request, the legacy FourCC header.

Layout: "DDS " + a 124-byte header (height at byte 12, width 16, mip count 28, pixel format at
76 with its FourCC at 84), for FourCC "DX10" a 20-byte extension at 128 (dxgiFormat, resource
dimension 3 = 2D texture, misc flag 0, array size 1, misc flags 2 = 0), then every level, the
base level first.
"""

from __future__ import annotations

import struct

from .texformats import TEXTURE_FORMATS, TextureFormat, level_bytes

__all__ = ["dds_bytes", "read_dds"]

_MAGIC = b"DDS "
_HEADER_SIZE = 124
_DDSD_CAPS, _DDSD_HEIGHT, _DDSD_WIDTH, _DDSD_PITCH = 0x1, 0x2, 0x4, 0x8
_DDSD_PIXELFORMAT, _DDSD_MIPMAPCOUNT, _DDSD_LINEARSIZE = 0x1000, 0x20000, 0x80000
_DDPF_FOURCC = 0x4
_DDSCAPS_COMPLEX, _DDSCAPS_TEXTURE, _DDSCAPS_MIPMAP = 0x8, 0x1000, 0x400000
_DIMENSION_TEXTURE2D = 3


def dds_bytes(levels: list[bytes], width: int, height: int, fmt: TextureFormat, *,
              legacy: bool = False) -> bytes:
    """A whole DDS file: header and ``levels`` (base level first, each exactly as big as
    :func:`heightnorm.formats.texformats.level_bytes` says).

    ``legacy``: the old FourCC header (``ATI2`` for BC5, ``ATI1`` for BC4, ``BC5S`` / ``BC4S``)
    instead of DX10, for tools that predate it; only for the block-compressed formats.

    Examples
    --------
    >>> from heightnorm.formats.dds import dds_bytes, read_dds
    >>> from heightnorm.formats.texformats import TEXTURE_FORMATS
    >>> data = dds_bytes([bytes(16)], 4, 4, TEXTURE_FORMATS["bc5"])
    >>> len(data), read_dds(data)["dxgi_format"]
    (164, 83)
    """
    if legacy and fmt.fourcc is None:
        raise ValueError(f"the legacy DDS header has no code for {fmt.name}; it exists for "
                         f"{', '.join(n for n, f in TEXTURE_FORMATS.items() if f.fourcc)}")
    w, h = width, height
    for k, level in enumerate(levels):
        need = level_bytes(fmt, w, h)
        if len(level) != need:
            raise ValueError(f"DDS level {k} ({w}x{h}) has {len(level)} bytes, not {need}")
        w, h = max(1, w // 2), max(1, h // 2)
    flags = _DDSD_CAPS | _DDSD_HEIGHT | _DDSD_WIDTH | _DDSD_PIXELFORMAT
    flags |= _DDSD_LINEARSIZE if fmt.compressed else _DDSD_PITCH
    caps = _DDSCAPS_TEXTURE
    if len(levels) > 1:
        flags |= _DDSD_MIPMAPCOUNT
        caps |= _DDSCAPS_COMPLEX | _DDSCAPS_MIPMAP
    pitch = level_bytes(fmt, width, height) if fmt.compressed else width * fmt.block_bytes
    fourcc = fmt.fourcc if legacy else b"DX10"
    pixel_format = struct.pack("<II4s5I", 32, _DDPF_FOURCC, fourcc, 0, 0, 0, 0, 0)
    header = struct.pack("<7I44x", _HEADER_SIZE, flags, height, width, pitch, 0, len(levels))
    header += pixel_format + struct.pack("<4I4x", caps, 0, 0, 0)
    assert len(header) == _HEADER_SIZE
    out = [_MAGIC, header]
    if not legacy:
        out.append(struct.pack("<5I", fmt.dxgi, _DIMENSION_TEXTURE2D, 0, 1, 0))
    out.extend(levels)
    return b"".join(out)


def read_dds(data: bytes) -> dict:
    """Parse a DDS file written by :func:`dds_bytes`: its header fields and levels.

    Returns a dict with ``width``, ``height``, ``mip_count``, ``fourcc``, ``dxgi_format`` (None
    for a legacy header), ``format`` (heightnorm's name, or None), ``header_bytes`` and
    ``levels`` (a list of bytes, base level first).
    """
    if data[:4] != _MAGIC or len(data) < 128:
        raise ValueError("not a DDS file (no 'DDS ' magic)")
    size, flags, height, width, pitch, depth, mips = struct.unpack_from("<7I", data, 4)
    if size != _HEADER_SIZE:
        raise ValueError(f"DDS header size {size}, not {_HEADER_SIZE}")
    fourcc = bytes(data[84:88])
    mips = max(1, mips)
    offset = 128
    dxgi = None
    if fourcc == b"DX10":
        dxgi, dimension, _misc, array_size, _misc2 = struct.unpack_from("<5I", data, 128)
        offset += 20
        fmt = next((f for f in TEXTURE_FORMATS.values() if f.dxgi == dxgi), None)
    else:
        fmt = next((f for f in TEXTURE_FORMATS.values() if f.fourcc == fourcc), None)
    levels = []
    if fmt is not None:
        w, h = width, height
        for _ in range(mips):
            n = level_bytes(fmt, w, h)
            levels.append(bytes(data[offset:offset + n]))
            offset += n
            w, h = max(1, w // 2), max(1, h // 2)
    return dict(width=width, height=height, mip_count=mips, fourcc=fourcc, dxgi_format=dxgi,
                format=fmt.name if fmt else None, flags=flags, pitch=pitch,
                header_bytes=128 + (20 if dxgi is not None else 0), levels=levels,
                trailing_bytes=len(data) - offset)
