"""Malformed files, odd-but-valid images, interrupts and concurrent callers (issue: robustness)."""

import multiprocessing
import os
import signal
import subprocess
import sys
import time

import numpy as np
import OpenImageIO as oiio
import pytest

import heightnorm as hn
from heightnorm.cli import main


def _write_channels(path, array):
    """Write any channel count with OpenImageIO directly (write_image stops at 4)."""
    h, w, c = array.shape
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(w, h, c, "uint8")
    spec.attribute("oiio:UnassociatedAlpha", 1)
    assert out.open(str(path), spec)
    assert out.write_image(array)
    out.close()


@pytest.fixture
def bad_files(tmp_path):
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (48, 40, 3), dtype=np.uint8)
    good = tmp_path / "src"
    good.mkdir()
    hn.write_image(good / "a.png", img)
    hn.write_image(good / "a.tif", img)
    hn.write_image(good / "a.exr", img.astype(np.float32) / 255, bits=16)
    d = tmp_path / "in"
    d.mkdir()
    files = {}
    (d / "zero.png").write_bytes(b"")
    files["zero.png"] = "empty"
    for ext in ("png", "tif", "exr"):
        data = (good / f"a.{ext}").read_bytes()
        (d / f"trunc_{ext}.{ext}").write_bytes(data[: len(data) // 2])
        files[f"trunc_{ext}.{ext}"] = "truncated"
    for ext in ("png", "tif", "exr", "jpg", "bmp"):  # (TGA has no magic number to check)
        (d / f"random_{ext}.{ext}").write_bytes(rng.bytes(2000))
        files[f"random_{ext}.{ext}"] = "readable"
    nan = np.ones((6, 6, 1), np.float16)
    nan[2, 3] = np.nan
    hn.write_image(d / "nan16.exr", nan, bits=16)
    files["nan16.exr"] = "NaN"
    inf = np.ones((6, 6, 1), np.float32)
    inf[0, 0] = np.inf
    hn.write_image(d / "inf.tif", inf, bits=32)
    files["inf.tif"] = "NaN"
    return d, files, img


def test_bad_files_in_a_batch(bad_files, tmp_path, capsys):
    d, files, img = bad_files
    hn.write_image(d / "ok.png", img)
    out = tmp_path / "out"
    rc = main(["normal", str(d), "--out-dir", str(out)])
    captured = capsys.readouterr()
    assert rc == 1
    assert "Traceback" not in captured.err
    lines = [line for line in captured.err.splitlines() if line.startswith("heightnorm: error:")]
    for name, words in files.items():
        mine = [line for line in lines if f"{name}:" in line or f"{name} " in line]
        assert len(mine) == 1, (name, captured.err)
        assert words in mine[0], mine[0]
    assert os.listdir(out) == ["ok_normal.png"]  # the rest of the batch is processed
    np.testing.assert_array_equal(hn.read_image(out / "ok_normal.png"), hn.normal_map(img))
    assert f"failed {len(files)}" in captured.err
    assert not [p for p in os.listdir(d) if p.startswith(".")]  # no temporary files


def test_wrong_extension_and_unusual_valid_images(tmp_path, capsys):
    rng = np.random.default_rng(8)
    img = rng.integers(0, 256, (30, 20, 3), dtype=np.uint8)
    hn.write_image(tmp_path / "real.png", img)
    os.rename(tmp_path / "real.png", tmp_path / "real.jpg")  # a PNG named .jpg
    assert main(["normal", str(tmp_path / "real.jpg"), "-q"]) == 0
    np.testing.assert_array_equal(hn.read_image(tmp_path / "real_normal.png"),
                                  hn.normal_map(img))
    cases = {"one.png": rng.integers(0, 256, (1, 1, 1), dtype=np.uint8),
             "row.png": rng.integers(0, 256, (1, 17, 1), dtype=np.uint8),
             "col.png": rng.integers(0, 256, (13, 1, 1), dtype=np.uint8),
             "ga.png": rng.integers(0, 256, (9, 7, 2), dtype=np.uint8),
             "six.tif": rng.integers(0, 256, (8, 9, 6), dtype=np.uint8)}
    for name, arr in cases.items():
        _write_channels(tmp_path / name, arr)
        for filt in hn.FILTERS:
            for edge in hn.EDGES:
                out = tmp_path / f"{name}_{filt}_{edge}.png"
                assert main(["normal", str(tmp_path / name), "-o", str(out), "--filter", filt,
                             "--edge", edge, "--alpha", "keep", "-q"]) == 0, name
                got = hn.read_image(out)
                want = hn.normal_map(arr[..., :4], filter=filt, edge=edge)
                np.testing.assert_array_equal(got[..., :3], want)
                if arr.shape[2] in (2, 6):
                    alpha = arr[..., 1] if arr.shape[2] == 2 else arr[..., 3]
                    np.testing.assert_array_equal(got[..., 3], alpha)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("case", ["missing_dir", "readonly_dir", "same", "exists", "folder"])
def test_bad_outputs(tmp_path, capsys, case):
    src = tmp_path / "h.png"
    hn.write_image(src, np.zeros((8, 8), np.uint8))
    before = src.read_bytes()
    if case == "missing_dir":
        target, words = tmp_path / "nope" / "o.png", "does not exist"
    elif case == "readonly_dir":
        if os.geteuid() == 0:  # root ignores permission bits; /proc refuses new files to all
            target, words = "/proc/heightnorm_o.png", "cannot write"
        else:
            ro = tmp_path / "ro"
            ro.mkdir()
            ro.chmod(0o555)
            target, words = ro / "o.png", "cannot write"
    elif case == "same":
        target, words = src, "input"
    elif case == "exists":
        target, words = tmp_path / "o.png", "already exists"
        (tmp_path / "o.png").write_bytes(b"keep me")
    else:
        target, words = tmp_path, "folder"
    listing = sorted(os.listdir(tmp_path))
    assert main(["normal", str(src), "-o", str(target)]) == 1
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert src.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == listing
    if case == "exists":
        assert (tmp_path / "o.png").read_bytes() == b"keep me"


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_batch_leaves_only_complete_files(tmp_path, sig, code):
    src = tmp_path / "in"
    src.mkdir()
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (768, 768), dtype=np.uint8)
    for i in range(40):
        hn.write_image(src / f"t{i:02d}.png", np.roll(img, i, axis=0))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "heightnorm", "normal", str(src), "--out-dir",
                             str(out), "--jobs", "2", "--png-compression", "6"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not (out.exists() and any(
            not p.startswith(".") for p in os.listdir(out))):
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    names = os.listdir(out)
    assert names and not [p for p in names if p.startswith(".")]  # no temporary files
    assert len(names) < 40
    for name in names:
        i = int(name[1:3])
        np.testing.assert_array_equal(hn.read_image(out / name),
                                      hn.normal_map(np.roll(img, i, axis=0)))


def _spawned_normal_map(seed):
    rng = np.random.default_rng(seed)
    return hn.normal_map(rng.random((40, 30), dtype=np.float32))


def test_multiprocessing_spawn():
    hn.normal_map(np.zeros((4, 4), np.uint8))  # OpenCL already used in this process
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        results = pool.map(_spawned_normal_map, range(4))
    for seed, got in enumerate(results):
        np.testing.assert_array_equal(got, _spawned_normal_map(seed))


@pytest.mark.parametrize("value", [np.float32(2.5), 3, np.int64(-4), 1e6])
def test_strength_number_types(value):
    n = hn.height_to_normal(np.eye(5), strength=value)
    assert np.isfinite(n).all()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 1e7, 1e300, None,
                                   True, "2", 1j])
def test_hostile_strengths(value):
    with pytest.raises((ValueError, TypeError), match="strength"):
        hn.normal_map(np.zeros((4, 4), np.uint8), strength=value)


@pytest.mark.parametrize("kwargs", [dict(source=None), dict(filter=3), dict(edge=""),
                                    dict(convention="OpenGL "), dict(bits="8"), dict(bits=True)])
def test_hostile_names(kwargs):
    with pytest.raises(ValueError) as info:
        hn.normal_map(np.zeros((4, 4), np.uint8), **kwargs)
    assert "must be" in str(info.value)


def test_uint16_bigendian_noncontiguous_readonly():
    rng = np.random.default_rng(4)
    img = rng.integers(0, 65536, (21, 33, 3), dtype=np.uint16)
    want = hn.normal_map(img)
    big = img.astype(">u2")
    big.flags.writeable = False
    np.testing.assert_array_equal(hn.normal_map(big), want)
    np.testing.assert_array_equal(hn.normal_map(np.asfortranarray(img)), want)
    wide = np.zeros((21, 66, 3), np.uint16)
    wide[:, ::2] = img
    np.testing.assert_array_equal(hn.normal_map(wide[:, ::2]), want)


def test_native_library_chatter_is_not_shown(tmp_path):
    rng = np.random.default_rng(9)
    hn.write_image(tmp_path / "a.png", rng.integers(0, 256, (64, 64, 3), dtype=np.uint8))
    data = bytearray((tmp_path / "a.png").read_bytes())
    data[200] ^= 0xFF  # breaks an IDAT CRC: libpng prints "libpng error: ..." to fd 2
    (tmp_path / "bad.png").write_bytes(bytes(data))
    run = subprocess.run([sys.executable, "-m", "heightnorm", "normal", str(tmp_path / "bad.png")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert run.stderr.count("\n") == 1 and "bad.png" in run.stderr, run.stderr
    assert not (tmp_path / "bad_normal.png").exists()
