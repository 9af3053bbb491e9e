"""read_image / write_image round trips and clear errors."""

import os

import numpy as np
import pytest

import heightnorm as hn


@pytest.mark.parametrize("ext, dtype, bits", [
    (".png", np.uint8, None), (".png", np.uint16, None), (".tif", np.uint8, None),
    (".tif", np.uint16, None), (".tif", np.float32, None), (".exr", np.float32, 32),
    (".exr", np.float16, 16), (".tga", np.uint8, None),
])
@pytest.mark.parametrize("channels", [1, 2, 3, 4])
def test_round_trip(tmp_path, rng, ext, dtype, bits, channels):
    if dtype in (np.uint8, np.uint16):
        a = rng.integers(0, np.iinfo(dtype).max + 1, (13, 17, channels), dtype=dtype)
    else:
        a = rng.random((13, 17, channels)).astype(dtype)
    if channels in (2, 4):
        a[..., -1] = a[..., -1].max() if ext == ".tga" else a[..., -1]
    path = tmp_path / f"img{ext}"
    hn.write_image(path, a, bits=bits)
    back = hn.read_image(path)
    assert back.shape == a.shape
    assert back.dtype == a.dtype
    np.testing.assert_array_equal(back, a)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left


def test_bits_conversion(tmp_path):
    f = np.array([[[0.0, 0.5, 1.0]]], np.float32)
    hn.write_image(tmp_path / "a.png", f, bits=8)
    assert hn.read_image(tmp_path / "a.png").tolist() == [[[0, 128, 255]]]
    hn.write_image(tmp_path / "b.exr", np.array([[[0, 255]]], np.uint8), bits=16)
    assert hn.read_image(tmp_path / "b.exr").tolist() == [[[0.0, 1.0]]]


def _png_chunks(path):
    import struct
    data, i, kinds = path.read_bytes(), 8, []
    while i < len(data):
        n = struct.unpack(">I", data[i:i + 4])[0]
        kinds.append(data[i + 4:i + 8].decode())
        i += 12 + n
    return kinds


def test_normal_maps_are_raw_not_srgb(tmp_path):
    hn.write_image(tmp_path / "n.png", np.full((2, 2, 3), 128, np.uint8))
    chunks = _png_chunks(tmp_path / "n.png")
    assert not {"sRGB", "gAMA", "iCCP", "cHRM"} & set(chunks), chunks
    hn.write_image(tmp_path / "preview.png", np.full((2, 2, 3), 128, np.uint8), srgb=True)
    assert "sRGB" in _png_chunks(tmp_path / "preview.png")


def test_write_refuses_overwrite_and_bad_targets(tmp_path):
    a = np.zeros((2, 2, 3), np.uint8)
    hn.write_image(tmp_path / "x.png", a)
    with pytest.raises(FileExistsError, match="x.png"):
        hn.write_image(tmp_path / "x.png", a)
    hn.write_image(tmp_path / "x.png", a + 1, overwrite=True)
    assert hn.read_image(tmp_path / "x.png")[0, 0, 0] == 1
    with pytest.raises(FileNotFoundError, match="missing"):
        hn.write_image(tmp_path / "missing" / "x.png", a)
    with pytest.raises(ValueError, match="png"):
        hn.write_image(tmp_path / "f.png", a.astype(np.float32), bits=32)
    with pytest.raises(ValueError, match="cannot write"):
        hn.write_image(tmp_path / "x.xyz", a)
    with pytest.raises(ValueError):
        hn.write_image(tmp_path / "y.png", np.zeros((2, 2, 5), np.uint8))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]


def test_read_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.png"):
        hn.read_image(tmp_path / "nope.png")
    with pytest.raises(IsADirectoryError):
        hn.read_image(tmp_path)
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(OSError, match="empty"):
        hn.read_image(tmp_path / "empty.png")
    (tmp_path / "junk.png").write_bytes(os.urandom(500))
    with pytest.raises(OSError, match="junk.png"):
        hn.read_image(tmp_path / "junk.png")
    hn.write_image(tmp_path / "good.png", np.random.default_rng(0).integers(
        0, 255, (64, 64, 3), dtype=np.uint8))
    data = (tmp_path / "good.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(OSError, match="cut.png"):
        hn.read_image(tmp_path / "cut.png")


def test_header_claiming_huge_size_is_refused(tmp_path):
    import struct
    import zlib

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b"")
    (tmp_path / "huge.png").write_bytes(png)
    with pytest.raises(OSError, match="huge.png"):
        hn.read_image(tmp_path / "huge.png")
