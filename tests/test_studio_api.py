"""heightnorm studio over HTTP: settings in, PNG out (equal to the library's), the security
checks with their statuses, Save equal to the CLI's file, no overwrite without a confirm, and the
command line."""

import base64
import http.client
import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import build_parser, main
from heightnorm.studio.api import LIT_SIZES, Studio, downscale, png_bytes
from heightnorm.studio.options import (
    command_argv,
    command_line,
    default_settings,
    describe,
    library_options,
    parse_settings,
)
from heightnorm.studio.server import StudioServer

ROOT = os.path.join(os.path.dirname(__file__), "..")


@pytest.fixture
def image_path(tmp_path):
    rng = np.random.default_rng(7)
    folder = tmp_path / "textures"
    folder.mkdir()
    path = folder / "rock.png"
    hn.write_image(path, rng.integers(0, 256, (48, 64, 3), dtype=np.uint8))
    return path


def _serve(studio, **options):
    server = StudioServer(studio, **options)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    return server


@pytest.fixture
def server(image_path):
    studio = Studio()
    studio.load_file(image_path)
    server = _serve(studio, max_upload=64 << 10)
    yield server
    server.shutdown()
    server.server_close()
    studio.close()


def call(server, method, path, body=None, headers=None, token=True):
    """(status, headers, body) of one request, with the token unless ``token`` is False."""
    if token:
        path += ("&" if "?" in path else "?") + f"token={server.token}"
    if isinstance(body, dict):
        body = json.dumps(body).encode()
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    try:
        connection.request(method, path, body=body, headers=headers or {})
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


def decode_png(data: bytes, tmp_path, name="got.png") -> np.ndarray:
    """Decode with OpenImageIO (an independent decoder of the page's PNGs)."""
    path = tmp_path / name
    path.write_bytes(data)
    return hn.read_image(path)


def data_url_bytes(url: str) -> bytes:
    assert url.startswith("data:image/png;base64,")
    return base64.b64decode(url.split(",", 1)[1])


# -- settings in, PNG out ----------------------------------------------------------------------

CASES = [
    {},
    {"strength": 3.5, "filter": "sobel5", "edge": "clamp", "convention": "directx"},
    {"strength": -2, "invert_x": True, "invert_y": True, "source": "max", "srgb": True,
     "invert": True},
    {"blur": 1.5, "flatten": 12, "detail": [0.5, 1, 1.5, 2], "dequantize": True,
     "filter": "scharr3", "edge": "mirror"},
]


@pytest.mark.parametrize("settings", CASES)
@pytest.mark.parametrize("quality", ["full", "draft"])
def test_render_equals_the_library(server, image_path, tmp_path, settings, quality):
    status, headers, body = call(server, "POST", "/api/render",
                                 {"settings": settings, "quality": quality})
    assert status == 200, body
    assert headers["Content-Type"] == "application/json"
    result = json.loads(body)
    got = decode_png(data_url_bytes(result["normal"]), tmp_path)
    options = library_options(parse_settings(settings))
    want = hn.normal_map(hn.read_image(image_path), **options)  # bits 8: what the page shows
    np.testing.assert_array_equal(got, want)  # 64x48 < 512: the draft is the image itself
    lit = decode_png(data_url_bytes(result["lit"]), tmp_path, "lit.png")
    side = LIT_SIZES[quality]
    albedo = hn.read_image(image_path)  # 64x48: the draft's albedo is the image, too
    want_lit = hn.render_preview(want, albedo=albedo, shape="sphere",
                                 size=(side, side), light=(-0.5, 0.5, 1.0),
                                 convention=options["convention"], float_encoding="packed")
    np.testing.assert_array_equal(lit, want_lit)
    assert result["command"] == command_line(str(image_path), parse_settings(settings))


@pytest.mark.parametrize("quality", ["full", "draft"])
def test_height_view_is_filter_height(server, image_path, tmp_path, quality):
    from heightnorm.studio.api import stretch_to_grey
    settings = {"blur": 1.5, "flatten": 8, "source": "max", "invert": True}
    status, _, body = call(server, "POST", "/api/render", {
        "settings": settings, "quality": quality, "view": {"input": "height"}})
    assert status == 200, body
    got = decode_png(data_url_bytes(json.loads(body)["height"]), tmp_path)[..., 0]
    height = hn.height_from_image(hn.read_image(image_path), source="max", invert=True)
    want = stretch_to_grey(hn.filter_height(height, blur=1.5, flatten=8))
    np.testing.assert_array_equal(got, want)
    assert want.min() == 0 and want.max() == 255
    status, _, body = call(server, "POST", "/api/render", {"view": {"input": "depth"}})
    assert status == 400 and "input must be one of image, height" in json.loads(body)["error"]


def test_draft_scales_pixel_settings(tmp_path):
    rng = np.random.default_rng(3)
    image = rng.integers(0, 65536, (200, 1030, 1), dtype=np.uint16)  # factor 3 to <= 512
    path = tmp_path / "wide.png"
    hn.write_image(path, image)
    studio = Studio()
    try:
        info = studio.load_file(path)
        assert info["draft_scale"] == pytest.approx(1 / 3)
        got = studio.normal_map({"strength": 6, "blur": 3, "flatten": 30}, quality="draft")
        small, scale = downscale(image, 512)
        assert small.shape == (66, 343, 1) and scale == pytest.approx(1 / 3)
        # the box average, checked against float64 numpy
        block = image[:3, :3, 0].astype(np.float64).mean()
        assert small[0, 0, 0] == int(np.floor(block + 0.5))
        want = hn.normal_map(small, strength=6 * scale, blur=3 * scale, flatten=30 * scale)
        np.testing.assert_array_equal(got, want)
        # sent to the page at most 256 px (the lit preview is made from the 343 px map)
        sent = studio.render({"strength": 6, "blur": 3, "flatten": 30}, quality="draft")
        shown = decode_png(sent["normal_png"], tmp_path)
        np.testing.assert_array_equal(shown, downscale(want, 256)[0])
        assert shown.shape == (33, 171, 3)
        full = studio.normal_map({"strength": 6, "blur": 3, "flatten": 30}, quality="full")
        np.testing.assert_array_equal(full, hn.normal_map(image, strength=6, blur=3,
                                                          flatten=30))
    finally:
        studio.close()


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float16])
@pytest.mark.parametrize("factor", [2, 3, 17])
def test_downscale_is_the_box_mean(dtype, factor):
    rng = np.random.default_rng(factor)
    shape = (factor * 5 + 1, factor * 7 + factor - 1, 3)  # remainders are cropped
    if np.dtype(dtype).kind == "u":
        image = rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)
    else:
        image = rng.random(shape).astype(dtype)
    got, scale = downscale(image, -(-max(shape) // factor))
    assert scale == 1 / factor and got.dtype == dtype
    blocks = image[:5 * factor, :7 * factor].astype(np.float64)
    want = blocks.reshape(5, factor, 7, factor, 3).mean(axis=(1, 3))
    if np.dtype(dtype).kind == "u":
        np.testing.assert_array_equal(got, np.floor(want + 0.5))
    else:
        np.testing.assert_allclose(got, want, rtol=2e-3 if dtype == np.float16 else 1e-6)


def test_png_encoder_round_trips(tmp_path):
    rng = np.random.default_rng(1)
    for shape in ((5, 7), (9, 4, 3), (1, 1, 1)):
        array = rng.integers(0, 256, shape, dtype=np.uint8)
        for level in (0, 1, 9):
            got = decode_png(png_bytes(array, level=level), tmp_path)
            np.testing.assert_array_equal(got.reshape(array.shape), array)


def test_bad_settings_are_refused_naming_the_option(server):
    for settings, words in (({"strength": "abc"}, "--strength"), ({"blur": -1}, "--blur"),
                            ({"filter": "nope"}, "--filter"), ({"bits": 12}, "--bits"),
                            ({"detail": [1, 2]}, "--detail"), ({"colour": 1}, "unknown"),
                            ({"convention": "metal"}, "--directx")):
        status, _, body = call(server, "POST", "/api/render", {"settings": settings})
        assert status == 400, settings
        assert words in json.loads(body)["error"]


def test_bad_upload_gets_the_cli_message(server):
    status, _, body = call(server, "POST", "/api/upload?name=broken.png", b"not an image")
    assert status == 400
    message = json.loads(body)["error"]
    assert message.startswith("broken.png: ") and "\n" not in message
    assert "heightnorm-studio" not in message  # the work folder is not shown


def test_upload_then_render(server, tmp_path):
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (32, 40), dtype=np.uint8)
    status, _, body = call(server, "POST", "/api/upload?name=../../up%20load.png",
                           png_bytes(image))
    assert status == 200, body
    info = json.loads(body)
    assert info["name"] == "up load.png" and (info["width"], info["height"]) == (40, 32)
    status, _, body = call(server, "POST", "/api/render",
                           {"id": info["id"], "settings": {"strength": 2}, "quality": "full"})
    got = decode_png(data_url_bytes(json.loads(body)["normal"]), tmp_path)
    np.testing.assert_array_equal(got, hn.normal_map(image, strength=2))
    status, _, body = call(server, "POST", "/api/render", {"id": info["id"] - 1})
    assert status == 409  # a request for the image that was replaced


# -- the command line --------------------------------------------------------------------------

def _parsed(command: str, parser=None):
    words = shlex.split(command)
    assert words[:2] == ["heightnorm", "normal"]
    return (parser or build_parser()).parse_args(words[1:])


def test_every_control_is_a_cli_option_with_its_default():
    parser_defaults = vars(build_parser().parse_args(["normal", "x.png"]))
    controls = describe()
    assert [c["dest"] for c in controls] == list(default_settings())
    for control in controls:
        assert control["default"] == parser_defaults[control["dest"]]
        assert control["help"] and "%(" not in control["help"]
    wanted = {"source", "srgb", "invert", "strength", "filter", "edge", "convention",
              "invert_x", "invert_y", "dequantize", "flatten", "blur", "detail", "bits"}
    assert {c["dest"] for c in controls} == wanted


def _random_settings(rng):
    out = {}
    for control in describe():
        if rng.random() < 0.5:
            continue
        kind = control["kind"]
        if kind == "flag":
            value = bool(rng.integers(2))
        elif kind == "choice":
            value = control["choices"][rng.integers(len(control["choices"]))]
        elif kind == "number":
            value = float(np.round(rng.uniform(control["min"], control["max"]), 3))
        else:
            value = [float(np.round(rng.uniform(-2, 4), 2)) for _ in range(4)]
        out[control["dest"]] = value
    return out


def test_command_line_parses_to_the_same_settings():
    rng = np.random.default_rng(0)
    cases = CASES + [{"strength": 0.1 + 0.2}, {"strength": -1e-7}, {"detail": [-1, 0, 1, 2]},
                     {"flatten": 0}, {"bits": 16, "source": "alpha"}, {"blur": 1 / 3}]
    cases += [_random_settings(rng) for _ in range(200)]
    parser = build_parser()
    for values in cases:
        settings = parse_settings(values)
        args = _parsed(command_line("dir with space/rock 1.png", settings, out_dir="out dir"),
                       parser)
        assert args.inputs == ["dir with space/rock 1.png"] and args.out_dir == "out dir"
        for dest, value in settings.items():
            assert getattr(args, dest) == value, (dest, values)


def test_command_shows_only_changes():
    assert command_argv(default_settings()) == []
    assert command_argv(parse_settings({"strength": 8.0, "flatten": 0})) == []


def test_command_endpoint(server, image_path):
    status, _, body = call(server, "POST", "/api/command", {"settings": {"strength": 4.5}})
    assert status == 200
    result = json.loads(body)
    assert result["command"] == f"heightnorm normal {image_path} --strength 4.5"
    assert result["output"] == str(image_path.with_name("rock_normal.png"))


# -- Save, Download ----------------------------------------------------------------------------

def _timeless(data: bytes) -> bytes:
    """The file with OpenEXR's write time (its DateTime/capDate attribute) blanked: two
    writes a second apart differ only there. PNG files carry no time."""
    return re.sub(rb"\d{4}:\d\d:\d\d \d\d:\d\d:\d\d", b"#" * 19, data)


@pytest.mark.parametrize("settings", [{"strength": 2.5, "blur": 1.0, "edge": "clamp"},
                                      {"bits": 16, "convention": "directx"},
                                      {"bits": 32}])
def test_save_and_download_equal_the_cli(server, image_path, tmp_path, settings):
    status, _, body = call(server, "POST", "/api/save", {"settings": settings})
    assert status == 200, body
    saved = image_path.parent / ("rock_normal.exr" if settings.get("bits") == 32
                                 else "rock_normal.png")
    assert json.loads(body)["path"] == str(saved)
    # the command line the page shows, run as is in another folder
    status, _, body = call(server, "POST", "/api/command", {"settings": settings})
    words = shlex.split(json.loads(body)["command"])
    copy = tmp_path / "cli" / "rock.png"
    copy.parent.mkdir()
    copy.write_bytes(image_path.read_bytes())
    assert main([words[1], str(copy), *words[3:], "-q"]) == 0
    cli_file = copy.with_name(saved.name)
    assert _timeless(saved.read_bytes()) == _timeless(cli_file.read_bytes())
    status, headers, data = call(server, "POST", "/api/download", {"settings": settings})
    assert status == 200 and _timeless(data) == _timeless(cli_file.read_bytes())
    assert saved.name in headers["Content-Disposition"]


def test_save_never_overwrites_without_confirm(server, image_path):
    output = image_path.with_name("rock_normal.png")
    output.write_bytes(b"precious")
    status, _, body = call(server, "POST", "/api/save", {"settings": {"strength": 3}})
    assert status == 409
    answer = json.loads(body)
    assert answer["exists"] is True and answer["path"] == str(output)
    assert output.read_bytes() == b"precious"
    status, _, body = call(server, "POST", "/api/save", {"settings": {"strength": 3},
                                                           "overwrite": True})
    assert status == 200
    np.testing.assert_array_equal(hn.read_image(output),
                                  hn.normal_map(hn.read_image(image_path), strength=3))
    assert sorted(p.name for p in image_path.parent.iterdir()) == ["rock.png", "rock_normal.png"]


def test_upload_saves_in_out_dir_under_a_safe_name(image_path, tmp_path):
    studio = Studio(out_dir=tmp_path / "maps")
    (tmp_path / "maps").mkdir()
    server = _serve(studio)
    try:
        data = image_path.read_bytes()
        status, _, body = call(server, "POST", "/api/upload?name=..%2F..%2Fevil.png", data)
        assert status == 200
        status, _, body = call(server, "POST", "/api/save", {"settings": {}})
        assert status == 200
        assert json.loads(body)["path"] == str(tmp_path / "maps" / "evil_normal.png")
        assert sorted(os.listdir(tmp_path / "maps")) == ["evil_normal.png"]
        status, _, body = call(server, "POST", "/api/command", {"settings": {}})
        assert json.loads(body)["command"] == \
            f"heightnorm normal evil.png --out-dir {tmp_path / 'maps'}"
    finally:
        server.shutdown()
        server.server_close()
        studio.close()
    assert not studio.work_dir.exists()


# -- security ----------------------------------------------------------------------------------

def test_token_is_required(server):
    for path in ("/", "/app.js", "/api/options"):
        assert call(server, "GET", path, token=False)[0] == 403
        assert call(server, "GET", path + "?token=wrong", token=False)[0] == 403
        assert call(server, "GET", path)[0] == 200
    assert call(server, "POST", "/api/save", {"settings": {}}, token=False)[0] == 403
    status, _, body = call(server, "GET", "/")
    assert server.token.encode() in body and b"__TOKEN__" not in body


def test_host_header_is_checked(server):
    port = server.port
    for host in (f"evil.example:{port}", f"127.0.0.1.nip.io:{port}", "127.0.0.1:1",
                 "localhost"):
        assert call(server, "GET", "/api/options", headers={"Host": host})[0] == 421, host
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}"):
        assert call(server, "GET", "/api/options", headers={"Host": host})[0] == 200, host
    with socket.create_connection(("127.0.0.1", port), timeout=30) as raw:  # no Host at all
        raw.sendall(f"GET /api/options?token={server.token} HTTP/1.0\r\n\r\n".encode())
        assert raw.recv(64).split()[1] == b"421"


def test_cross_origin_requests_are_refused(server, image_path):
    output = image_path.with_name("rock_normal.png")
    for headers in ({"Origin": "http://evil.example"}, {"Origin": "null"},
                    {"Origin": f"http://127.0.0.1:{server.port + 1}"},
                    {"Sec-Fetch-Site": "cross-site"}):
        status, _, _ = call(server, "POST", "/api/save", {"settings": {}}, headers=headers)
        assert status == 403, headers
    assert not output.exists()
    same = {"Origin": f"http://127.0.0.1:{server.port}", "Sec-Fetch-Site": "same-origin"}
    assert call(server, "POST", "/api/save", {"settings": {}}, headers=same)[0] == 200
    assert output.exists()


def test_upload_size_limit(server):
    def declared(path, length):  # the refusal comes before the body is read
        connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
        connection.putrequest("POST", f"{path}&token={server.token}")
        connection.putheader("Content-Length", str(length))
        connection.endheaders()
        response = connection.getresponse()
        body = response.read()
        connection.close()
        return response.status, body

    status, body = declared("/api/upload?name=big.png", (64 << 10) + 1)
    assert status == 413 and "--max-upload" in json.loads(body)["error"]
    assert declared("/api/render?", (1 << 20) + 1)[0] == 413
    status, _, _ = call(server, "POST", "/api/upload?name=small.png", b"\0" * 100)
    assert status == 400  # within the limit: read, and refused as an image
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    connection.putrequest("POST", f"/api/upload?name=x.png&token={server.token}")
    connection.putheader("Transfer-Encoding", "chunked")
    connection.endheaders()
    assert connection.getresponse().status == 411
    connection.close()


def test_no_path_from_the_request(server):
    for path in ("/../../etc/passwd", "/static/../server.py", "/app.js/..", "/index.html",
                 "/api/../app.js"):
        assert call(server, "GET", path)[0] == 404, path
    assert call(server, "PUT", "/api/save", b"{}")[0] == 405


def test_security_headers(server):
    _, headers, _ = call(server, "GET", "/")
    assert headers["Referrer-Policy"] == "no-referrer"
    assert headers["X-Frame-Options"] == "DENY"
    assert "default-src 'self'" in headers["Content-Security-Policy"]


def test_binds_loopback_only(image_path):
    studio = Studio()
    server = StudioServer(studio)
    try:
        assert server.server_address[0] == "127.0.0.1"
        assert server.url.startswith(f"http://127.0.0.1:{server.port}/?token=")
    finally:
        server.server_close()
        studio.close()


# -- coalescing --------------------------------------------------------------------------------

def test_latest_settings_win(server):
    results = {}

    def render(strength):
        status, _, body = call(server, "POST", "/api/render",
                               {"settings": {"strength": strength}, "quality": "draft"})
        results[strength] = json.loads(body)

    threads = []
    with server.studio.compute_lock:  # the device is busy: requests pile up
        for k, strength in enumerate((1.0, 2.0, 3.0)):
            threads.append(threading.Thread(target=render, args=(strength,)))
            threads[-1].start()
            deadline = time.monotonic() + 30
            while server.renders._issued < k + 1 and time.monotonic() < deadline:
                time.sleep(0.01)
    for thread in threads:
        thread.join(60)
    assert results[1.0] == {"superseded": True} and results[2.0] == {"superseded": True}
    assert "--strength 3" in results[3.0]["command"] and "normal" in results[3.0]


# -- the command -------------------------------------------------------------------------------

def test_cli_serves_and_stops_cleanly_on_ctrl_c(image_path, tmp_path):
    work = tmp_path / "tmp"
    work.mkdir()
    env = dict(os.environ, TMPDIR=str(work), PYTHONPATH=ROOT)
    process = subprocess.Popen(
        [sys.executable, "-m", "heightnorm", "studio", str(image_path), "--no-browser",
         "--host", "127.0.0.2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env)
    try:
        line = process.stdout.readline()
        assert line.startswith("heightnorm studio: http://127.0.0.2:"), line
        url = line.split()[-1]
        port = int(url.split(":")[2].split("/")[0])
        token = url.split("token=")[1]
        connection = http.client.HTTPConnection("127.0.0.2", port, timeout=60)
        connection.request("GET", f"/api/options?token={token}")
        response = connection.getresponse()
        assert response.status == 200
        assert json.loads(response.read())["image"]["name"] == str(image_path)
        connection.close()
        assert os.listdir(work)  # the work folder exists while serving
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert "warning: --host 127.0.0.2" in err and "Traceback" not in err
    assert os.listdir(work) == []  # nothing left behind


def test_cli_bad_image_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"nope")
    assert main(["studio", str(bad), "--no-browser"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("heightnorm: error: ") and str(bad) in err and "\n" not in err


def test_page_files_ship_as_package_data():
    import fnmatch
    from pathlib import Path
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    config = tomllib.loads(Path(ROOT, "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "heightnorm.studio" in config["packages"]
    patterns = config["package-data"]["heightnorm.studio"]
    static = Path(ROOT, "heightnorm", "studio", "static")
    for path in static.iterdir():
        name = path.relative_to(static.parent).as_posix()
        assert any(fnmatch.fnmatch(name, p) for p in patterns), name
    assert {p.name for p in static.iterdir()} >= {"index.html", "app.js", "style.css"}


def test_view_defaults_match_the_cli_preview_options():
    from heightnorm.preview.render import DEFAULT_LIGHT, SHAPES
    from heightnorm.studio.api import DEFAULT_VIEW
    from heightnorm.studio.options import normal_parser
    actions = {a.dest: a for a in normal_parser()._actions}
    assert DEFAULT_VIEW["shape"] == actions["preview_shape"].default  # heightnorm normal --preview
    assert tuple(actions["preview_shape"].choices) == SHAPES
    assert tuple(DEFAULT_VIEW["light"]) == DEFAULT_LIGHT  # --preview-light's default


def test_page_works_offline():
    from pathlib import Path
    static = Path(ROOT, "heightnorm", "studio", "static")
    for path in static.iterdir():
        text = path.read_text()
        assert "http://" not in text and "https://" not in text, path.name  # no CDN, no fonts
        assert "//cdn" not in text and "@import" not in text, path.name
