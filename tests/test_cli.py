"""The CLI end to end, through main() and through the installed command."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import main


def test_default_output_and_refusal(sample, capsys):
    assert main(["normal", str(sample)]) == 0
    out = sample.with_name("gravel_normal.png")
    assert capsys.readouterr().out.strip() == str(out)
    got = hn.read_image(out)
    np.testing.assert_array_equal(got, hn.normal_map(hn.read_image(sample)))
    before = out.read_bytes()
    assert main(["normal", str(sample)]) == 1
    err = capsys.readouterr().err
    assert "already exists" in err and "gravel_normal.png" in err and "Traceback" not in err
    assert out.read_bytes() == before
    assert main(["normal", str(sample), "--overwrite", "--strength", "2"]) == 0
    assert out.read_bytes() != before


def test_options_reach_the_library(sample, tmp_path):
    out = tmp_path / "n16.tif"
    args = ["normal", str(sample), "-o", str(out), "--strength", "3.5", "--filter", "sobel5",
            "--edge", "clamp", "--directx", "--invert-x", "--bits", "16", "--source", "max",
            "--srgb", "--invert-height"]
    assert main(args) == 0
    want = hn.normal_map(hn.read_image(sample), bits=16, strength=3.5, filter="sobel5",
                         edge="clamp", convention="directx", invert_x=True, source="max",
                         srgb=True, invert=True)
    np.testing.assert_array_equal(hn.read_image(out), want)


def test_bits32_defaults_to_exr(sample):
    assert main(["normal", str(sample), "--bits", "32", "-q"]) == 0
    got = hn.read_image(sample.with_name("gravel_normal.exr"))
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, hn.normal_map(hn.read_image(sample), bits=32), atol=0)


def test_alpha_modes(tmp_path):
    rgba = np.random.default_rng(1).integers(0, 255, (16, 16, 4), dtype=np.uint8)
    hn.write_image(tmp_path / "c.png", rgba)
    assert main(["normal", str(tmp_path / "c.png"), "-o", str(tmp_path / "k.png"),
                 "--alpha", "keep"]) == 0
    kept = hn.read_image(tmp_path / "k.png")
    assert kept.shape == (16, 16, 4)
    np.testing.assert_array_equal(kept[..., 3], rgba[..., 3])
    np.testing.assert_array_equal(kept[..., :3], hn.normal_map(rgba))
    assert main(["normal", str(tmp_path / "c.png"), "-o", str(tmp_path / "h.png"),
                 "--alpha", "height", "--bits", "16"]) == 0
    h = hn.read_image(tmp_path / "h.png")[..., 3]
    want = np.floor(hn.height_from_image(rgba).astype(np.float64) * 65535 + 0.5)
    assert np.abs(h.astype(float) - want).max() <= 1


@pytest.mark.parametrize("args, words", [
    (["normal", "{tmp}/missing.png"], "missing.png: no such file"),
    (["normal", "{tmp}/junk.png"], "junk.png"),
    (["normal", "{sample}", "--source", "alpha", "-o", "{tmp}/o.png"], "alpha"),
    (["normal", "{sample}", "-o", "{sample}", "--overwrite"], "input"),
    (["normal", "{sample}", "-o", "{tmp}/nodir/o.png"], "does not exist"),
    (["normal", "{sample}", "-o", "{tmp}/o.png", "--bits", "32"], "32-bit"),
    (["normal", "{tmp}/nan.exr", "-o", "{tmp}/o.png"], "NaN"),
    (["normal", "{sample}", "-o", "{tmp}"], "folder"),
])
def test_bad_input_messages(sample, tmp_path, capsys, args, words):
    (tmp_path / "junk.png").write_bytes(b"not a png at all" * 10)
    hn.write_image(tmp_path / "nan.exr", np.array([[[np.nan]]], np.float32))
    before = sorted(os.listdir(tmp_path))
    argv = [a.format(tmp=tmp_path, sample=sample) for a in args]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and err.count("\n") == 1, err
    assert sorted(os.listdir(tmp_path)) == before


@pytest.mark.parametrize("args", [["normal", "x.png", "--filter", "sobel7"],
                                  ["normal", "x.png", "--edge", "repeat"],
                                  ["normal", "x.png", "--strength", "nan"],
                                  ["normal", "x.png", "--strength", "inf"],
                                  ["normal", "x.png", "--source", "luma"],
                                  ["normal", "x.png", "--bits", "12"]])
def test_bad_arguments_exit_2(args, capsys):
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "error: argument" in err and "Traceback" not in err


def test_debug_shows_traceback(tmp_path):
    with pytest.raises(FileNotFoundError):
        main(["--debug", "normal", str(tmp_path / "missing.png")])


def test_installed_command(sample, tmp_path):
    exe = shutil.which("heightnorm") or os.path.join(os.path.dirname(sys.executable), "heightnorm")
    out = tmp_path / "cmd.png"
    run = subprocess.run([exe, "normal", str(sample), "-o", str(out)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == str(out)
    assert hn.read_image(out).shape == (512, 512, 3)
    for args in (["--help"], ["normal", "--help"], ["--version"], ["devices"]):
        run = subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, (args, run.stderr)
    assert "--strength" in subprocess.run([exe, "normal", "--help"], capture_output=True,
                                          text=True).stdout
    run = subprocess.run([exe, "normal", str(tmp_path / "missing.png")], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 1 and "missing.png" in run.stderr and "Traceback" not in run.stderr
