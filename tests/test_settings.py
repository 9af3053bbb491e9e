"""MapSettings: one object per conversion, built once from keyword options or the CLI."""

import dataclasses
import inspect
import json

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import build_parser
from heightnorm.cli.common import map_settings
from heightnorm.settings import (
    DetailSettings,
    HeightSettings,
    MapSettings,
    NormalSettings,
    OutputSettings,
)
from heightnorm.validate import (
    check_bool,
    check_int,
    check_real,
    check_size,
    check_vector3,
    check_weights,
)

#: Every option with a value other than its default.
CHANGED = dict(source="max", srgb=True, invert=True, blur=1.5, detail=(1.0, 2.0, 3.0, 4.0),
               flatten=9.0, dequantize=True, strength=3.0, filter="sobel5", edge="clamp",
               convention="directx", invert_x=True, invert_y=True, bits=16, alpha="keep")


def test_option_names_are_every_stage_field_once():
    names = MapSettings.option_names()
    assert len(names) == len(set(names)) == len(CHANGED)
    assert set(names) == set(CHANGED)


def test_public_functions_take_exactly_the_settings_options():
    # The keyword options of normal_map are the settings' (less the files-only alpha): an
    # option added to one and not the other fails here.
    normal_map = set(inspect.signature(hn.normal_map).parameters) - {"image", "device"}
    assert normal_map == set(MapSettings.option_names()) - {"alpha"}
    height = set(inspect.signature(hn.height_to_normal).parameters) - {"height", "device"}
    stages = (DetailSettings, NormalSettings)
    assert height == {f.name for s in stages for f in dataclasses.fields(s)}


def test_from_options_groups_by_stage_and_validates():
    s = MapSettings.from_options(**CHANGED)
    assert s.height == HeightSettings("max", True, True)
    assert s.detail == DetailSettings(1.5, (1, 2, 3, 4), 9.0, True)
    assert s.normals == NormalSettings(3.0, "sobel5", "clamp", "directx", True, True)
    assert s.output == OutputSettings(16, "keep")
    assert s.options() == CHANGED
    assert MapSettings.from_options() == MapSettings()
    assert s.replace(bits=8).output.bits == 8 and s.replace(bits=8).normals == s.normals
    with pytest.raises(TypeError, match="unknown option.*strenght"):
        MapSettings.from_options(strenght=2)
    with pytest.raises(ValueError, match="bits"):
        MapSettings.from_options(bits=12)
    with pytest.raises(ValueError, match="alpha"):
        MapSettings.from_options(alpha="premultiplied")


def test_halo_is_the_normals_and_detail_radius():
    s = MapSettings.from_options(filter="sobel5", blur=2.0)
    assert s.halo == 2 + 8 == s.normals.radius + s.detail.radius


def test_to_dict_is_plain_json_and_round_trips():
    s = MapSettings.from_options(**CHANGED)
    data = json.loads(json.dumps(s.to_dict()))
    assert set(data) == {"height", "detail", "normals", "output"}
    assert data["detail"]["detail"] == [1.0, 2.0, 3.0, 4.0]
    assert MapSettings.from_dict(data) == s
    assert MapSettings.from_dict({}) == MapSettings()
    assert MapSettings.from_dict({"normals": {"strength": 2}}).normals.strength == 2.0


@pytest.mark.parametrize("data, error, words", [
    ({"colour": {}}, ValueError, "unknown stage"),
    ({"normals": {"strenght": 1}}, ValueError, "unknown field.*strenght"),
    ({"normals": [1]}, TypeError, "normals"),
    ({"normals": {"filter": "sobel7"}}, ValueError, "filter"),
    ([1, 2], TypeError, "dict"),
])
def test_from_dict_rejects_what_it_cannot_read(data, error, words):
    with pytest.raises(error, match=words):
        MapSettings.from_dict(data)


def test_settings_reproduce_the_call():
    rng = np.random.default_rng(3)
    img = (rng.random((24, 40, 3)) * 255).astype(np.uint8)
    options = {k: v for k, v in CHANGED.items() if k != "alpha"}
    direct = hn.normal_map(img, **options)
    again = MapSettings.from_dict(json.loads(json.dumps(
        MapSettings.from_options(**options).to_dict())))
    replay = {k: v for k, v in again.options().items() if k != "alpha"}
    np.testing.assert_array_equal(hn.normal_map(img, **replay), direct)


def test_every_cli_option_reaches_the_settings():
    argv = ["normal", "x.png", "--source", "max", "--srgb", "--invert-height", "--blur", "1.5",
            "--detail", "1,2,3,4", "--flatten", "9", "--dequantize", "-s", "3", "--filter",
            "sobel5", "--edge", "clamp", "--directx", "--invert-x", "--invert-y", "--bits", "16",
            "--alpha", "keep"]
    settings = map_settings(build_parser().parse_args(argv))
    assert settings == MapSettings.from_options(**CHANGED)
    default = map_settings(build_parser().parse_args(["normal", "x.png"]))
    assert default == MapSettings()


def test_validation_messages_name_the_argument_and_the_values():
    with pytest.raises(ValueError, match=r"ambient must be a finite number in \[0, 1\]"):
        check_real("ambient", 2.0, low=0, high=1)
    with pytest.raises(TypeError, match="ambient must be a real number, not str"):
        check_real("ambient", "2")
    with pytest.raises(ValueError, match=r"jobs must be a positive integer, not 0"):
        check_int("jobs", 0, low=1)
    with pytest.raises(ValueError, match=r"loop must be an integer in \[0, 9\], not True"):
        check_int("loop", True, low=0, high=9)
    with pytest.raises(TypeError, match="compare must be True or False"):
        check_bool("compare", 1)
    with pytest.raises(ValueError, match="light must be a non-zero direction"):
        check_vector3("light", (0, 0, 0))
    with pytest.raises(ValueError, match=r"size must be \(width, height\) with each in"):
        check_size("size", (0, 4), maximum=16)
    with pytest.raises(ValueError, match="detail must have 4 weights"):
        check_weights("detail", (1, 2), count=4)
    # The CLI form (name None) starts where argparse's "argument --x:" leaves off.
    with pytest.raises(ValueError, match="^must be a finite number in"):
        check_real(None, 2.0, low=0, high=1)
