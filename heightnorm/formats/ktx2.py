"""KTX2 files (Khronos KTX 2.0): header, level index, data format descriptor, levels.

Layout: the 12-byte identifier; vkFormat, typeSize, pixelWidth, pixelHeight, pixelDepth (0),
layerCount (0), faceCount (1), levelCount, supercompressionScheme (0 none, 2 Zstd); the index
(DFD offset and length, key/value offset and length, supercompression global data offset and
length); one (byteOffset, byteLength, uncompressedByteLength) entry per level, the base level
first; the data format descriptor (a basic block: colour model BC4 131 / BC5 132 / RGBSDA 1,
primaries unspecified, transfer linear); key/value data (KTXwriter); then the levels, the
smallest first, each aligned (to 16 bytes for BC5, 8 for BC4, 4 otherwise; no alignment with
Zstd).
"""

from __future__ import annotations

import math
import struct

from .texformats import TEXTURE_FORMATS, TextureFormat, level_bytes

__all__ = ["KTX2_IDENTIFIER", "ktx2_bytes", "read_ktx2"]

KTX2_IDENTIFIER = bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
_HEADER = struct.Struct("<9I")  # vkFormat .. supercompressionScheme
_INDEX = struct.Struct("<4I2Q")
_LEVEL = struct.Struct("<3Q")
SUPERCOMPRESSION = {None: 0, "zstd": 2}

_MODEL_RGBSDA, _MODEL_BC4, _MODEL_BC5 = 1, 131, 132
_PRIMARIES_UNSPECIFIED, _TRANSFER_LINEAR = 0, 1
_QUALIFIER_SIGNED = 0x40  # in the sample's channel byte: bits 4-7 are qualifiers


def _dfd(fmt: TextureFormat) -> bytes:
    """The data format descriptor: total size, then one basic descriptor block."""
    samples = []
    if fmt.compressed:
        model = _MODEL_BC5 if fmt.channels == 2 else _MODEL_BC4
        for c in range(fmt.channels):  # BC5: red (0), green (1); BC4: data (0)
            samples.append((c * 64, 64, c))
        dims = (3, 3, 0, 0)
    else:
        model = _MODEL_RGBSDA
        bits = 8 * fmt.type_size
        channel_ids = (0, 1, 2, 15)[:fmt.channels]  # R, G, B, A
        samples = [(k * bits, bits, cid) for k, cid in enumerate(channel_ids)]
        dims = (0, 0, 0, 0)
    block = struct.pack("<II", 0, (2 | ((24 + 16 * len(samples)) << 16)))
    block += bytes([model, _PRIMARIES_UNSPECIFIED, _TRANSFER_LINEAR, 0])
    block += bytes(dims)
    block += bytes([fmt.block_bytes, 0, 0, 0, 0, 0, 0, 0])
    for offset, length, channel in samples:
        qualifiers = _QUALIFIER_SIGNED if fmt.signed else 0
        word0 = offset | ((length - 1) << 16) | ((channel | qualifiers) << 24)
        if fmt.compressed:
            lower, upper = (0x80000000, 0x7FFFFFFF) if fmt.signed else (0, 0xFFFFFFFF)
        else:
            lower, upper = 0, (1 << length) - 1
        block += struct.pack("<I4BII", word0, 0, 0, 0, 0, lower, upper)
    return struct.pack("<I", 4 + len(block)) + block


def _key_values(pairs: dict[str, str]) -> bytes:
    out = b""
    for key in sorted(pairs):
        entry = key.encode() + b"\0" + pairs[key].encode() + b"\0"
        out += struct.pack("<I", len(entry)) + entry + bytes(-len(entry) % 4)
    return out


def ktx2_bytes(levels: list[bytes], width: int, height: int, fmt: TextureFormat, *,
               supercompression: str | None = None, writer: str = "heightnorm") -> bytes:
    """A whole KTX2 file from ``levels`` (base level first).

    ``supercompression``: None (default) or "zstd" (each level compressed on its own; needs the
    ``zstandard`` package).

    Examples
    --------
    >>> from heightnorm.formats.ktx2 import ktx2_bytes, read_ktx2
    >>> from heightnorm.formats.texformats import TEXTURE_FORMATS
    >>> info = read_ktx2(ktx2_bytes([bytes(16)], 4, 4, TEXTURE_FORMATS["bc5"]))
    >>> info["vk_format"], info["level_count"], info["dfd"]["color_model"]
    (141, 1, 132)
    """
    if supercompression not in SUPERCOMPRESSION:
        raise ValueError(f"supercompression must be None or 'zstd', not {supercompression!r}")
    w, h = width, height
    for k, level in enumerate(levels):
        need = level_bytes(fmt, w, h)
        if len(level) != need:
            raise ValueError(f"KTX2 level {k} ({w}x{h}) has {len(level)} bytes, not {need}")
        w, h = max(1, w // 2), max(1, h // 2)
    stored = list(levels)
    if supercompression == "zstd":
        try:
            import zstandard
        except ImportError:
            raise ImportError("KTX2 Zstd supercompression needs the 'zstandard' package "
                              "(pip install zstandard)") from None
        compressor = zstandard.ZstdCompressor(level=19)
        stored = [compressor.compress(level) for level in levels]
        align = 1
    else:
        align = math.lcm(fmt.block_bytes, 4)
    dfd = _dfd(fmt)
    kvd = _key_values({"KTXwriter": writer})
    index_end = len(KTX2_IDENTIFIER) + _HEADER.size + _INDEX.size + _LEVEL.size * len(levels)
    dfd_offset = index_end
    kvd_offset = dfd_offset + len(dfd)
    position = kvd_offset + len(kvd)
    offsets = [0] * len(levels)
    body = []
    for k in reversed(range(len(levels))):  # the smallest level first
        pad = -position % align
        body.append(bytes(pad))
        position += pad
        offsets[k] = position
        body.append(stored[k])
        position += len(stored[k])
    header = _HEADER.pack(fmt.vk, fmt.type_size, width, height, 0, 0, 1, len(levels),
                          SUPERCOMPRESSION[supercompression])
    index = _INDEX.pack(dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0)
    level_index = b"".join(_LEVEL.pack(offsets[k], len(stored[k]), len(levels[k]))
                           for k in range(len(levels)))
    return b"".join([KTX2_IDENTIFIER, header, index, level_index, dfd, kvd, *body])


def read_ktx2(data: bytes) -> dict:
    """Parse a KTX2 file: header fields, index, level index, DFD basics, key/values, levels
    (decompressed if Zstd; base level first)."""
    if data[:12] != KTX2_IDENTIFIER:
        raise ValueError("not a KTX2 file (bad identifier)")
    (vk, type_size, width, height, depth, layers, faces, level_count,
     scheme) = _HEADER.unpack_from(data, 12)
    dfd_off, dfd_len, kvd_off, kvd_len, sgd_off, sgd_len = _INDEX.unpack_from(data, 48)
    entries = [_LEVEL.unpack_from(data, 80 + _LEVEL.size * k) for k in range(max(1, level_count))]
    total, = struct.unpack_from("<I", data, dfd_off)
    word1, = struct.unpack_from("<I", data, dfd_off + 8)
    model, primaries, transfer, flags = data[dfd_off + 12:dfd_off + 16]
    block_size = word1 >> 16
    samples = []
    for s in range((block_size - 24) // 16):
        word0, _pos, lower, upper = struct.unpack_from("<I4sII", data, dfd_off + 28 + 16 * s)
        samples.append(dict(bit_offset=word0 & 0xFFFF, bit_length=((word0 >> 16) & 0xFF) + 1,
                            channel=(word0 >> 24) & 0xF, qualifiers=(word0 >> 24) & 0xF0,
                            lower=lower, upper=upper))
    kv = {}
    p = kvd_off
    while p < kvd_off + kvd_len:
        n, = struct.unpack_from("<I", data, p)
        key, _, value = bytes(data[p + 4:p + 4 + n]).partition(b"\0")
        kv[key.decode()] = value.rstrip(b"\0").decode()
        p += 4 + n + (-n % 4)
    levels = []
    for offset, length, raw_length in entries:
        chunk = bytes(data[offset:offset + length])
        if scheme == 2:
            import zstandard
            chunk = zstandard.ZstdDecompressor().decompress(chunk, max_output_size=raw_length)
        levels.append(chunk)
    fmt = next((f.name for f in TEXTURE_FORMATS.values() if f.vk == vk), None)
    return dict(vk_format=vk, format=fmt, type_size=type_size, width=width, height=height,
                depth=depth, layer_count=layers, face_count=faces, level_count=level_count,
                supercompression=scheme, dfd_offset=dfd_off, dfd_length=dfd_len,
                kvd_offset=kvd_off, kvd_length=kvd_len, sgd_offset=sgd_off,
                sgd_length=sgd_len, level_index=entries, key_values=kv, levels=levels,
                dfd=dict(total_size=total, color_model=model, color_primaries=primaries,
                         transfer=transfer, flags=flags, version=word1 & 0xFFFF,
                         block_size=block_size,
                         texel_block=tuple(b + 1 for b in data[dfd_off + 16:dfd_off + 20]),
                         bytes_plane0=data[dfd_off + 20], samples=samples))
