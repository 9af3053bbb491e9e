"""Batch conversion through the CLI: naming, folders, globs, partial failure, exit codes."""

import os

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import main


@pytest.fixture
def textures(tmp_path):
    rng = np.random.default_rng(2)
    folder = tmp_path / "textures"
    folder.mkdir()
    images = {}
    for i, ext in enumerate([".png", ".tif", ".png", ".tga"]):
        img = (rng.random((20 + i, 30)) * 255).astype(np.uint8)
        hn.write_image(folder / f"t{i}{ext}", img)
        images[f"t{i}"] = img
    (folder / "notes.txt").write_text("not an image")
    return folder, images


def test_folder_to_out_dir(textures, tmp_path, capsys):
    folder, images = textures
    out = tmp_path / "normals"
    assert main(["normal", str(folder), "--out-dir", str(out), "--jobs", "2"]) == 0
    captured = capsys.readouterr()
    assert sorted(os.listdir(out)) == [f"t{i}_normal.png" for i in range(4)]
    for stem, img in images.items():
        np.testing.assert_array_equal(hn.read_image(out / f"{stem}_normal.png"),
                                      hn.normal_map(img))
    assert "converted 4, skipped 0, failed 0" in captured.err
    assert len(captured.out.split()) == 4


def test_outputs_beside_inputs_are_not_inputs_again(textures, capsys):
    folder, _ = textures
    assert main(["normal", str(folder), "-q"]) == 0
    assert main(["normal", str(folder), "--skip-existing"]) == 0
    err = capsys.readouterr().err
    assert "converted 0, skipped 4, failed 0" in err  # t*_normal.png are not taken as inputs


def test_globs_suffix_format_and_partial_failure(textures, tmp_path, capsys):
    folder, images = textures
    (folder / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    out = tmp_path / "o"
    rc = main(["normal", str(folder / "*.png"), str(folder / "t3.tga"), str(tmp_path / "no.png"),
               "--out-dir", str(out), "--suffix", "_n", "--format", "tif", "--jobs", "3"])
    assert rc == 1
    err = capsys.readouterr().err
    assert sorted(os.listdir(out)) == ["t0_n.tif", "t2_n.tif", "t3_n.tif"]
    assert "broken.png" in err and "no.png: no such file" in err
    assert "converted 3, skipped 0, failed 2" in err
    assert "Traceback" not in err


def test_existing_outputs_fail_without_overwrite(textures, tmp_path, capsys):
    folder, _ = textures
    out = tmp_path / "o"
    assert main(["normal", str(folder), "--out-dir", str(out), "-q"]) == 0
    stamp = {p: os.path.getmtime(out / p) for p in os.listdir(out)}
    assert main(["normal", str(folder), "--out-dir", str(out)]) == 1
    assert "already exists" in capsys.readouterr().err
    assert {p: os.path.getmtime(out / p) for p in os.listdir(out)} == stamp
    assert main(["normal", str(folder), "--out-dir", str(out), "--overwrite", "-q"]) == 0


def test_duplicate_output_names(tmp_path, capsys):
    hn.write_image(tmp_path / "a.png", np.zeros((4, 4), np.uint8))
    hn.write_image(tmp_path / "a.tif", np.zeros((4, 4), np.uint8))
    rc = main(["normal", str(tmp_path / "a.png"), str(tmp_path / "a.tif"), "--out-dir",
               str(tmp_path / "o")])
    assert rc == 1
    assert "also the output of" in capsys.readouterr().err
    assert os.listdir(tmp_path / "o") == ["a_normal.png"]


def test_empty_glob_and_output_with_many_inputs(tmp_path, capsys):
    assert main(["normal", str(tmp_path / "*.png")]) == 1
    assert "no files match" in capsys.readouterr().err
    hn.write_image(tmp_path / "a.png", np.zeros((4, 4), np.uint8))
    hn.write_image(tmp_path / "b.png", np.zeros((4, 4), np.uint8))
    with pytest.raises(SystemExit) as info:
        main(["normal", str(tmp_path / "a.png"), str(tmp_path / "b.png"), "-o", "x.png"])
    assert info.value.code == 2


def test_quiet_prints_only_errors(textures, tmp_path, capsys):
    folder, _ = textures
    assert main(["normal", str(folder), "--out-dir", str(tmp_path / "o"), "-q"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
