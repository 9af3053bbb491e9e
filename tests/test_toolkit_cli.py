"""The toolkit commands end to end through main(): height, blend, convert, check, recorded
settings and normal --like."""

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import main
from heightnorm.formats.metadata import read_settings


@pytest.fixture
def height_file(tmp_path):
    y, x = np.mgrid[0:96, 0:96] * (2 * np.pi / 96)
    h = 0.5 + 0.2 * np.sin(x) * np.cos(2 * y) + 0.1 * np.sin(3 * x + y)
    path = tmp_path / "h.png"
    hn.write_image(path, np.round(h * 65535).astype(np.uint16)[:, :, None])
    return path


def test_normal_records_settings_and_same_settings_give_same_bytes(height_file, tmp_path,
                                                                  capsys):
    for name in ("a.png", "b.png", "c.tif", "d.tif", "e.exr", "f.exr"):
        bits = "32" if name.endswith("exr") else "8"
        assert main(["normal", str(height_file), "-o", str(tmp_path / name), "-s", "3",
                     "--bits", bits]) == 0
    for x, y in (("a.png", "b.png"), ("c.tif", "d.tif"), ("e.exr", "f.exr")):
        assert (tmp_path / x).read_bytes() == (tmp_path / y).read_bytes()
    settings = read_settings(tmp_path / "a.png")
    assert settings["command"] == "normal" and settings["strength"] == 3.0
    assert settings["version"] == hn.__version__ and settings["bits"] == 8
    raw = (tmp_path / "c.tif").read_bytes()
    assert str(tmp_path).encode() not in raw and b"h.png" not in raw
    assert read_settings(tmp_path / "e.exr")["bits"] == 32


def test_like_reuses_settings_explicit_options_win(height_file, tmp_path):
    old = tmp_path / "old.png"
    assert main(["normal", str(height_file), "-o", str(old), "-s", "3", "--filter", "scharr3",
                 "--edge", "mirror", "--directx"]) == 0
    same = tmp_path / "same.png"
    assert main(["normal", "--like", str(old), str(height_file), "-o", str(same)]) == 0
    assert same.read_bytes() == old.read_bytes()
    strong = tmp_path / "strong.png"
    assert main(["normal", "--like", str(old), "-s", "8", str(height_file), "-o",
                 str(strong)]) == 0  # 8 is the default, given explicitly: it wins
    got = read_settings(strong)
    assert got["strength"] == 8.0 and got["filter"] == "scharr3" and got["convention"] == \
        "directx"
    want = hn.normal_map(hn.read_image(height_file), strength=8, filter="scharr3",
                         edge="mirror", convention="directx")
    np.testing.assert_array_equal(hn.read_image(strong), want)


def test_like_without_settings_is_one_line(height_file, tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["normal", "--like", str(height_file), str(height_file), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "h.png" in err and "records no" in err and err.count("\n") == 1
    assert not out.exists()


def test_height_round_trip_16bit_and_exr(height_file, tmp_path, capsys):
    normal = tmp_path / "n.png"
    assert main(["normal", str(height_file), "-o", str(normal), "-s", "4",
                 "--filter", "prewitt3"]) == 0
    capsys.readouterr()
    assert main(["height", str(normal)]) == 0
    out = tmp_path / "n_height.png"
    assert capsys.readouterr().out.strip() == str(out)
    stored = hn.read_image(out)
    assert stored.dtype == np.uint16
    meta = read_settings(out)
    assert meta["filter"] == "prewitt3" and meta["strength"] == 4.0  # from the map's record
    height = stored[..., 0] / 65535.0 * meta["scale"] + meta["offset"]
    h = hn.read_image(height_file)[..., 0] / 65535.0
    rms = np.sqrt(np.mean((height - height.mean() - (h - h.mean())) ** 2))
    assert rms < 0.01 * np.ptp(h)
    exr = tmp_path / "h32.exr"
    assert main(["height", str(normal), "--bits", "32", "-o", str(exr), "-q"]) == 0
    np.testing.assert_allclose(hn.read_image(exr)[..., 0], height, atol=1e-4)
    assert main(["height", str(normal)]) == 1  # exists
    assert "already exists" in capsys.readouterr().err


def test_height_says_when_the_solve_is_iterative(height_file, tmp_path, capsys, monkeypatch):
    from heightnorm.cli import height as height_command
    monkeypatch.setattr(height_command, "_SLOW_NOTE_PIXELS", 96 * 96)
    for filt, edge, noted in (("sobel5", "clamp", True), ("sobel3", "clamp", False),
                              ("sobel5", "mirror", False)):
        normal = tmp_path / f"n_{filt}_{edge}.png"
        assert main(["normal", str(height_file), "-o", str(normal), "--filter", filt,
                     "--edge", edge]) == 0
        capsys.readouterr()
        assert main(["height", str(normal)]) == 0
        err = capsys.readouterr().err
        assert ("solved iteratively" in err) == noted, (filt, edge, err)
        assert main(["height", str(normal), "-q", "--overwrite"]) == 0
        assert capsys.readouterr().err == ""


def test_convert_flips_green_exactly(height_file, tmp_path, capsys):
    normal = tmp_path / "n.png"
    assert main(["normal", str(height_file), "-o", str(normal)]) == 0
    assert main(["convert", str(normal), "--to", "directx"]) == 0
    out = tmp_path / "n_directx.png"
    a, b = hn.read_image(normal), hn.read_image(out)
    np.testing.assert_array_equal(b[..., 1], 255 - a[..., 1])
    np.testing.assert_array_equal(b[..., [0, 2]], a[..., [0, 2]])
    same = tmp_path / "same.png"
    assert main(["convert", str(out), "--from", "directx", "--to", "directx", "-o",
                 str(same)]) == 0
    np.testing.assert_array_equal(hn.read_image(same), b)
    deep = tmp_path / "deep.tif"
    assert main(["convert", str(normal), "--bits", "16", "-o", str(deep)]) == 0
    np.testing.assert_allclose(hn.unpack_normals(hn.read_image(deep)),
                               hn.unpack_normals(a), atol=1e-4)
    assert main(["convert", str(normal), "-o", str(normal), "--overwrite"]) == 1
    assert "is an input" in capsys.readouterr().err


def test_blend_command(height_file, tmp_path):
    base, detail = tmp_path / "base.png", tmp_path / "detail.png"
    assert main(["normal", str(height_file), "-o", str(base)]) == 0
    assert main(["normal", str(height_file), "-o", str(detail), "-s", "2",
                 "--edge", "mirror"]) == 0
    out = tmp_path / "out.png"
    assert main(["blend", str(base), str(detail), "-o", str(out), "--method", "whiteout"]) == 0
    want = hn.blend_normals(hn.read_image(base), hn.read_image(detail), method="whiteout")
    np.testing.assert_array_equal(hn.read_image(out), want)
    assert read_settings(out)["method"] == "whiteout"


def test_check_prints_one_line_per_file(height_file, tmp_path, capsys):
    normal = tmp_path / "n.png"
    assert main(["normal", str(height_file), "-o", str(normal), "-s", "5"]) == 0
    flipped = tmp_path / "n_directx.png"
    assert main(["convert", str(normal), "--to", "directx", "-q"]) == 0
    truncated = tmp_path / "t.png"
    y, x = np.mgrid[0:64, 0:64] - 31.5  # a bump on a flat floor, stored by truncation
    n = hn.height_to_normal(np.exp(-(x**2 + y**2) / 60.0).astype(np.float32), strength=5)
    hn.write_image(truncated, np.floor((n + 1) / 2 * 255).astype(np.uint8))
    capsys.readouterr()
    assert main(["check", str(normal), str(flipped), str(truncated)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith(f"{normal}: opengl") and "unit length" in lines[0]
    assert "tiles" in lines[0] and "strength=5.0" in lines[0] and "flat 128,128,255" in lines[0]
    assert "directx" in lines[1]
    assert "no heightnorm settings" in lines[2] and "127,127,255 (truncated" in lines[2]


def test_bad_inputs_one_line_nothing_written(tmp_path, capsys):
    missing = tmp_path / "missing.png"
    for argv in (["check", str(missing)], ["height", str(missing)],
                 ["convert", str(missing), "--to", "directx"],
                 ["blend", str(missing), str(missing), "-o", str(tmp_path / "o.png")]):
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert "missing.png" in err and err.count("\n") == 1 and "Traceback" not in err
    grey = tmp_path / "grey.png"
    hn.write_image(grey, np.zeros((16, 16), np.uint8))
    assert main(["height", str(grey)]) == 1
    assert "grey.png" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grey.png"]


def test_float_maps_are_read_as_packed_or_unit(height_file, tmp_path, capsys):
    packed = tmp_path / "n32.exr"
    assert main(["normal", str(height_file), "-o", str(packed), "--bits", "32"]) == 0
    unit = tmp_path / "unit.exr"
    hn.write_image(unit, hn.unpack_normals(hn.read_image(packed)))  # no settings, has < 0
    capsys.readouterr()
    assert main(["check", str(packed), str(unit)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert all(": opengl" in line and "; unit length" in line for line in lines), lines
    assert main(["height", str(packed), "-q"]) == 0
    assert main(["height", str(unit), "-q"]) == 0
    a = hn.read_image(tmp_path / "n32_height.png")
    b = hn.read_image(tmp_path / "unit_height.png")
    assert np.abs(a.astype(np.int64) - b).max() <= 2
