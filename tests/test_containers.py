"""DDS and KTX2 files: sizes, header fields parsed back, OpenImageIO reading them, the
uncompressed formats, write_texture's checks, and the CLI."""

import os
import struct

import numpy as np
import pytest
from conftest import bpy_python, needs_bpy
from texture_maps import fbm_normals

import heightnorm
from heightnorm.cli import main
from heightnorm.formats.dds import read_dds
from heightnorm.formats.ktx2 import KTX2_IDENTIFIER, read_ktx2
from heightnorm.formats.texformats import TEXTURE_FORMATS, level_bytes
from heightnorm.texture.mips import mip_sizes

oiio = pytest.importorskip("OpenImageIO")


@pytest.fixture(scope="module")
def normals():
    return fbm_normals(64, seed=7)[:48, :40]  # not square, not a power of two


def all_levels_bytes(fmt, h, w):
    return sum(level_bytes(TEXTURE_FORMATS[fmt], lw, lh) for lh, lw in mip_sizes(h, w))


@pytest.mark.parametrize("texture", ["bc5", "bc5s", "rg8", "rg16", "rgba8"])
def test_dds_size_is_header_plus_all_levels(normals, tmp_path, texture):
    path = tmp_path / "n.dds"
    heightnorm.write_texture(path, normals, texture=texture)
    data = path.read_bytes()
    assert len(data) == 4 + 124 + 20 + all_levels_bytes(texture, 48, 40)
    info = read_dds(data)
    fmt = TEXTURE_FORMATS[texture]
    assert (info["width"], info["height"], info["mip_count"]) == (40, 48, 6)
    assert info["fourcc"] == b"DX10" and info["dxgi_format"] == fmt.dxgi
    assert info["trailing_bytes"] == 0
    dimension, misc, array_size = struct.unpack_from("<3I", data, 132)
    assert (dimension, misc, array_size) == (3, 0, 1)
    caps, = struct.unpack_from("<I", data, 108)
    assert caps == 0x1000 | 0x8 | 0x400000


def test_legacy_dds_and_no_mipmaps(normals, tmp_path):
    path = tmp_path / "n.dds"
    heightnorm.write_texture(path, normals, legacy_dds=True, mipmaps=False)
    data = path.read_bytes()
    assert len(data) == 128 + 10 * 12 * 16
    info = read_dds(data)
    assert info["fourcc"] == b"ATI2" and info["dxgi_format"] is None and info["mip_count"] == 1
    with pytest.raises(ValueError, match="legacy"):
        heightnorm.write_texture(tmp_path / "x.dds", normals, texture="rg8", legacy_dds=True)


@pytest.mark.parametrize("legacy", [False, True])
def test_openimageio_reads_our_dds(normals, tmp_path, legacy):
    path = tmp_path / "n.dds"
    heightnorm.write_texture(path, normals, legacy_dds=legacy)
    levels = read_dds(path.read_bytes())["levels"]
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        for k, (h, w) in enumerate(mip_sizes(48, 40)):
            assert inp.seek_subimage(0, k)
            pixels = inp.read_image("uint8")
            assert pixels.shape == (h, w, 2)
            ours = heightnorm.decode_bc5(levels[k], w, h)
            assert np.abs(pixels.astype(int) - ours).max() <= 1
    finally:
        inp.close()


def test_mip_levels_hold_the_renormalised_chain(normals, tmp_path):
    path = tmp_path / "n.dds"
    heightnorm.write_texture(path, normals, texture="rg16")
    levels = read_dds(path.read_bytes())["levels"]
    for k, expected in enumerate(heightnorm.normal_mips(normals)):
        h, w = expected.shape[:2]
        stored = np.frombuffer(levels[k], "<u2").reshape(h, w, 2)
        assert (stored == heightnorm.pack_normals(expected, bits=16)[..., :2]).all()
        # z rebuilt from the two channels within one level (at 8 bits)
        z = heightnorm.pack_normals(heightnorm.unpack_normals(stored))[..., 2].astype(int)
        assert np.abs(z - heightnorm.pack_normals(expected)[..., 2]).max() <= 1


@pytest.mark.parametrize("texture,vk,model,bytes_plane", [
    ("bc5", 141, 132, 16), ("bc5s", 142, 132, 16), ("rg8", 16, 1, 2), ("rgba8", 37, 1, 4)])
def test_ktx2_fields_parse_back(normals, tmp_path, texture, vk, model, bytes_plane):
    path = tmp_path / "n.ktx2"
    heightnorm.write_texture(path, normals, texture=texture)
    data = path.read_bytes()
    assert data[:12] == KTX2_IDENTIFIER
    info = read_ktx2(data)
    assert (info["vk_format"], info["type_size"], info["width"], info["height"]) == (vk, 1, 40, 48)
    assert (info["depth"], info["layer_count"], info["face_count"]) == (0, 0, 1)
    assert (info["level_count"], info["supercompression"]) == (6, 0)
    assert (info["sgd_offset"], info["sgd_length"]) == (0, 0)
    assert info["dfd_offset"] == 80 + 24 * 6
    assert info["kvd_offset"] == info["dfd_offset"] + info["dfd_length"]
    dfd = info["dfd"]
    assert dfd["total_size"] == info["dfd_length"]
    assert (dfd["color_model"], dfd["color_primaries"], dfd["transfer"]) == (model, 0, 1)
    assert dfd["version"] == 2 and dfd["bytes_plane0"] == bytes_plane
    fmt = TEXTURE_FORMATS[texture]
    assert len(dfd["samples"]) == (2 if fmt.compressed else fmt.channels)
    assert dfd["texel_block"][:2] == ((4, 4) if fmt.compressed else (1, 1))
    if fmt.compressed:
        assert [s["bit_length"] for s in dfd["samples"]] == [64, 64]
        assert [s["channel"] for s in dfd["samples"]] == [0, 1]
        assert all(s["qualifiers"] == (0x40 if fmt.signed else 0) for s in dfd["samples"])
    assert info["key_values"]["KTXwriter"] == "heightnorm"
    # levels: the base first in the index, the smallest first in the file, each aligned
    sizes = [level_bytes(fmt, w, h) for h, w in mip_sizes(48, 40)]
    offsets = [o for o, _, _ in info["level_index"]]
    assert [n for _, n, _ in info["level_index"]] == sizes
    assert [n for _, _, n in info["level_index"]] == sizes
    assert offsets == sorted(offsets, reverse=True)
    assert all(o % np.lcm(fmt.block_bytes, 4) == 0 for o in offsets)
    assert offsets[-1] >= info["kvd_offset"] + info["kvd_length"]
    assert offsets[0] + sizes[0] == len(data)
    padding = len(data) - info["kvd_offset"] - info["kvd_length"] - sum(sizes)
    assert 0 <= padding < len(sizes) * 16


def test_ktx2_levels_equal_dds_levels(normals, tmp_path):
    heightnorm.write_texture(tmp_path / "n.dds", normals)
    heightnorm.write_texture(tmp_path / "n.ktx2", normals)
    dds = read_dds((tmp_path / "n.dds").read_bytes())["levels"]
    assert read_ktx2((tmp_path / "n.ktx2").read_bytes())["levels"] == dds


def test_ktx2_zstd(normals, tmp_path):
    pytest.importorskip("zstandard")
    heightnorm.write_texture(tmp_path / "a.ktx2", normals)
    heightnorm.write_texture(tmp_path / "b.ktx2", normals, zstd=True)
    a = read_ktx2((tmp_path / "a.ktx2").read_bytes())
    b = read_ktx2((tmp_path / "b.ktx2").read_bytes())
    assert b["supercompression"] == 2 and b["levels"] == a["levels"]
    assert [u for _, _, u in b["level_index"]] == [len(x) for x in a["levels"]]
    with pytest.raises(ValueError, match="KTX2"):
        heightnorm.write_texture(tmp_path / "c.dds", normals, zstd=True)


def test_roughness_texture_is_bc4_of_roughness_mips(normals, tmp_path):
    path = tmp_path / "r.dds"
    heightnorm.write_roughness_texture(path, normals, 0.3)
    info = read_dds(path.read_bytes())
    assert info["dxgi_format"] == 80 and info["mip_count"] == 6
    for k, expected in enumerate(heightnorm.roughness_mips(normals, 0.3)):
        h, w = expected.shape
        decoded = heightnorm.decode_bc4(info["levels"][k], w, h).astype(float)
        assert np.abs(decoded - expected * 255).max() <= 3


def test_write_texture_checks(normals, tmp_path):
    path = tmp_path / "n.dds"
    heightnorm.write_texture(path, normals)
    with pytest.raises(FileExistsError, match="n.dds"):
        heightnorm.write_texture(path, normals)
    heightnorm.write_texture(path, normals, overwrite=True)
    with pytest.raises(ValueError, match=r"\.png"):
        heightnorm.write_texture(tmp_path / "n.png", normals)
    with pytest.raises(ValueError, match="texture"):
        heightnorm.write_texture(tmp_path / "m.dds", normals, texture="bc7")
    with pytest.raises(FileNotFoundError):
        heightnorm.write_texture(tmp_path / "no" / "m.dds", normals)
    assert sorted(os.listdir(tmp_path)) == ["n.dds"]  # nothing else left behind


def test_cli_normal_writes_bc5_with_mips(sample, tmp_path, capsys):
    out = tmp_path / "rock_n.dds"
    assert main(["normal", str(sample), "-o", str(out)]) == 0
    info = read_dds(out.read_bytes())
    assert info["dxgi_format"] == 83 and info["mip_count"] > 1
    png = tmp_path / "rock_n.png"
    assert main(["normal", str(sample), "-o", str(png)]) == 0
    packed = heightnorm.read_image(png)
    h, w = packed.shape[:2]
    decoded = heightnorm.decode_bc5(info["levels"][0], w, h).astype(int)
    # the gravel sample is rough at the default strength: BC5 costs ~2.6 levels here
    assert np.abs(decoded - packed[..., :2]).mean() < 4
    ktx = tmp_path / "out"
    ktx.mkdir()
    assert main(["normal", str(sample), "--out-dir", str(ktx), "--format", "ktx2",
                 "--roughness", "0.5", "--no-mipmaps", "-q"]) == 0
    names = sorted(os.listdir(ktx))
    assert names == ["gravel_normal.ktx2", "gravel_normal_roughness.ktx2"]
    assert read_ktx2((ktx / names[0]).read_bytes())["level_count"] == 1
    assert read_ktx2((ktx / names[1]).read_bytes())["vk_format"] == 139


def test_cli_refuses_bits_with_bc5(sample, tmp_path, capsys):
    out = tmp_path / "n.dds"
    assert main(["normal", str(sample), "-o", str(out), "--bits", "16"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("heightnorm: error: --bits")
    assert not out.exists()
    assert main(["normal", str(sample), "-o", str(out), "--bits", "16", "--texture",
                 "rg16"]) == 0


def test_cli_texture_command(sample, tmp_path, capsys):
    png = tmp_path / "n.png"
    assert main(["normal", str(sample), "-o", str(png)]) == 0
    capsys.readouterr()
    out = tmp_path / "n.ktx2"
    rough = tmp_path / "r.dds"
    assert main(["texture", str(png), "-o", str(out), "--roughness", "0.4",
                 "--roughness-out", str(rough), "--mip-filter", "kaiser"]) == 0
    assert capsys.readouterr().out.split() == [str(out), str(rough)]
    assert read_ktx2(out.read_bytes())["vk_format"] == 141
    assert read_dds(rough.read_bytes())["dxgi_format"] == 80
    assert main(["texture", str(png), "-o", str(out)]) == 1  # exists
    assert "already exists" in capsys.readouterr().err
    assert main(["texture", str(png), "-o", str(tmp_path / "x.png")]) == 1
    assert ".dds or .ktx2" in capsys.readouterr().err
    flipped = tmp_path / "f.dds"
    assert main(["texture", str(png), "-o", str(flipped), "--flip-green", "--texture",
                 "rg8", "--no-mipmaps"]) == 0
    stored = np.frombuffer(read_dds(flipped.read_bytes())["levels"][0], np.uint8)
    packed = heightnorm.read_image(png)
    g = stored.reshape(packed.shape[0], packed.shape[1], 2)[..., 1].astype(int)
    assert np.abs(g - (255 - packed[..., 1].astype(int))).max() <= 1


@pytest.mark.parametrize("extra,words", [
    (["-o", "{tmp}/n.png", "--roughness", "0.5"], "--roughness"),
    (["-o", "{tmp}/n.dds", "--preview", "{tmp}/p.png"], "--preview"),
    (["-o", "{tmp}/n.dds", "--alpha", "height"], "--alpha"),
    (["-o", "{tmp}/n.dds", "--roughness-out", "{tmp}/r.dds"], "needs --roughness"),
    (["-o", "{tmp}/n.dds", "--roughness", "{tmp}/missing.png"], "missing.png"),
    (["-o", "{tmp}/n.dds", "--zstd"], "KTX2"),
])
def test_cli_texture_option_errors(sample, tmp_path, capsys, extra, words):
    args = ["normal", str(sample)] + [a.format(tmp=tmp_path) for a in extra]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert sorted(os.listdir(tmp_path)) == ["gravel.png"]  # nothing written


@pytest.mark.parametrize("container", ["dds", "ktx2"])
@pytest.mark.parametrize("texture", ["bc5", "bc5s", "rg8", "rg16", "rgba8"])
def test_read_texture_gives_the_base_level_back(normals, tmp_path, container, texture):
    """heightnorm reads its own textures (KTX2, which OpenImageIO cannot, and DDS): the base
    level decoded, as read_image returns it and `heightnorm check` reports on it."""
    from heightnorm.texture.read import read_texture
    path = tmp_path / f"n.{container}"
    heightnorm.write_texture(path, normals, texture=texture)
    image = read_texture(path)
    assert np.array_equal(heightnorm.read_image(path), image)
    h, w = normals.shape[:2]
    fmt = TEXTURE_FORMATS[texture]
    assert image.shape == (h, w, fmt.channels)
    if fmt.signed:
        want, got = normals[..., :2], image
        tolerance = 1.5 / 127
    else:
        top = 65535.0 if texture == "rg16" else 255.0
        want, got = (normals + 1) / 2 * top, image[..., :3].astype(np.float64)
        want = want[..., :got.shape[2]]
        tolerance = 1.5 if fmt.compressed else 0.5 + 1e-9 * top
    error = np.abs(got - want[..., :got.shape[2]])
    assert error.mean() < tolerance and error.max() < 8 * tolerance


def test_read_texture_roughness_and_errors(normals, tmp_path, capsys):
    from heightnorm.texture.read import read_texture
    rough = tmp_path / "r.ktx2"
    heightnorm.write_roughness_texture(rough, normals, 0.5)
    values = read_texture(rough)
    assert values.shape == normals.shape[:2] + (1,) and values.dtype == np.uint8
    assert abs(int(values[0, 0, 0]) - 128) <= 1  # base level: the roughness itself
    bad = tmp_path / "bad.ktx2"
    bad.write_bytes(b"\xabKTX 20\xbb\r\n\x1a\n" + b"\0" * 20)
    with pytest.raises(OSError, match="bad.ktx2"):
        read_texture(bad)
    (tmp_path / "png.ktx2").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 100)
    assert main(["check", str(tmp_path / "png.ktx2")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "png.ktx2: not a readable KTX2 texture" in err[0]


def test_cli_check_reads_dds_and_ktx2(sample, tmp_path, capsys):
    for name in ("n.dds", "n.ktx2"):
        assert main(["normal", str(sample), "-o", str(tmp_path / name), "-q"]) == 0
    capsys.readouterr()
    assert main(["check", str(tmp_path / "n.dds"), str(tmp_path / "n.ktx2")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    for line in lines:
        assert "opengl" in line and "unit length" in line and "no heightnorm settings" in line


@needs_bpy
@pytest.mark.parametrize("legacy", [False, True])
def test_blender_reads_the_bc5_dds_within_a_level_and_rebuilds_z(tmp_path, legacy):
    """Blender 5 (the bpy wheel; its DDS reader is OpenImageIO's) loads a BC5 UNORM DDS, DX10
    or legacy ATI2, with red and green within one level of heightnorm's decoder (decoders round
    the interpolated values differently) and blue the rebuilt z."""
    import subprocess
    from pathlib import Path

    from heightnorm.texture.read import read_texture
    normals = fbm_normals(128, seed=3, tilt=20)
    path, out = tmp_path / "n.dds", tmp_path / "pixels.npy"
    heightnorm.write_texture(path, normals, legacy_dds=legacy)
    script = Path(__file__).parent / "blender" / "read_image.py"
    done = subprocess.run([bpy_python(), str(script), str(path), str(out)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    theirs = np.load(out).astype(np.float64)
    ours = read_texture(str(path)).astype(np.float64)
    assert theirs.shape == (128, 128, 4)
    assert np.abs(np.round(theirs[..., :2] * 255) - ours).max() <= 1
    x, y = theirs[..., 0] * 2 - 1, theirs[..., 1] * 2 - 1
    z = np.sqrt(np.clip(1 - x * x - y * y, 0, 1))
    assert np.abs(theirs[..., 2] * 2 - 1 - z).max() < 0.01
