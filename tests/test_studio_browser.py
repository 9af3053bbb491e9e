"""heightnorm studio's page in a real headless browser (Debian's chromium + chromium-driver, with
selenium): load the page, move the strength slider, see the preview and the command line change,
Save a file identical to the CLI's, and refuse to replace it without a confirm.

Skipped, saying why, where chromium, chromedriver or selenium are missing (``.ci/run`` installs
them, so CI always runs these tests)."""

import base64
import shlex
import shutil
import threading

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import build_parser, main
from heightnorm.studio.api import Studio
from heightnorm.studio.server import StudioServer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
try:
    import selenium  # noqa: F401
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service as ChromeService
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select, WebDriverWait
    HAVE_SELENIUM = True
except ImportError:
    HAVE_SELENIUM = False

pytestmark = [
    pytest.mark.skipif(not HAVE_SELENIUM, reason="selenium is not installed (pip install "
                                                 "'heightnorm[test]')"),
    pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                       reason="needs Debian's chromium and chromium-driver (apt-get install "
                              "chromium chromium-driver; .ci/run installs them)"),
]


def start_browser(width=1500, height=1000):
    """A headless Chromium driven by chromedriver (used by docs/make_studio_picture.py too)."""
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu",
                     "--disable-dev-shm-usage", f"--window-size={width},{height}",
                     "--no-first-run", "--disable-extensions"):
        options.add_argument(argument)
    service = ChromeService(executable_path=CHROMEDRIVER)
    return webdriver.Chrome(options=options, service=service)


@pytest.fixture(scope="module")
def browser():
    driver = start_browser()
    yield driver
    driver.quit()


@pytest.fixture
def studio_page(tmp_path):
    rng = np.random.default_rng(11)
    path = tmp_path / "pebbles.png"
    hn.write_image(path, rng.integers(0, 256, (96, 128, 3), dtype=np.uint8))
    studio = Studio()
    studio.load_file(path)
    server = StudioServer(studio)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    yield server, path
    server.shutdown()
    server.server_close()
    studio.close()


def _wait(driver, condition, timeout=60):
    return WebDriverWait(driver, timeout, poll_frequency=0.05).until(lambda d: condition(d))


def _renders(driver) -> int:
    return int(driver.find_element(By.TAG_NAME, "body").get_attribute("data-renders") or 0)


def _png(driver, element_id, tmp_path) -> np.ndarray:
    src = driver.find_element(By.ID, element_id).get_attribute("src")
    assert src.startswith("data:image/png;base64,")
    path = tmp_path / f"{element_id}.png"
    path.write_bytes(base64.b64decode(src.split(",", 1)[1]))
    return hn.read_image(path)


def test_slider_updates_preview_and_command_and_save_equals_cli(browser, studio_page, tmp_path):
    server, path = studio_page
    browser.get(server.url)
    _wait(browser, lambda d: _renders(d) >= 1)  # the first full render of the given image
    command = browser.find_element(By.ID, "command")
    _wait(browser, lambda d: command.text == f"heightnorm normal {path}")
    lit_before = browser.find_element(By.ID, "lit-view").get_attribute("src")
    normal_before = _png(browser, "normal-view", tmp_path)
    np.testing.assert_array_equal(normal_before, hn.normal_map(hn.read_image(path)))

    slider = browser.find_element(By.ID, "c-strength")
    assert slider.get_attribute("type") == "range" and slider.get_attribute("value") == "8"
    slider.send_keys(*[Keys.ARROW_LEFT] * 25)  # step 0.1: 8 -> 5.5, as a user's keys would
    _wait(browser, lambda d: command.text.endswith("--strength 5.5"))
    args = build_parser().parse_args(shlex.split(command.text)[1:])
    assert args.strength == 5.5 and args.inputs == [str(path)]

    want = hn.normal_map(hn.read_image(path), strength=5.5)
    view = browser.find_element(By.ID, "normal-view")
    _wait(browser, lambda d: view.get_attribute("data-quality") == "full"
          and np.array_equal(_png(d, "normal-view", tmp_path), want))
    assert browser.find_element(By.ID, "lit-view").get_attribute("src") != lit_before

    browser.find_element(By.ID, "save").click()
    message = browser.find_element(By.ID, "message")
    _wait(browser, lambda d: message.text.startswith("saved "))
    saved = path.with_name("pebbles_normal.png")
    assert message.text == f"saved {saved}"
    cli_copy = tmp_path / "cli" / "pebbles.png"
    cli_copy.parent.mkdir()
    shutil.copy(path, cli_copy)
    assert main(shlex.split(command.text)[1:2] + [str(cli_copy)]
                + shlex.split(command.text)[3:] + ["-q"]) == 0
    assert saved.read_bytes() == cli_copy.with_name("pebbles_normal.png").read_bytes()

    # Save again: the page asks; declining leaves the file as it was
    before = saved.read_bytes()
    slider.send_keys(Keys.ARROW_LEFT)
    _wait(browser, lambda d: command.text.endswith("--strength 5.4"))
    browser.find_element(By.ID, "save").click()
    alert = _wait(browser, lambda d: _alert(d))
    assert "already exists" in alert.text
    alert.dismiss()
    _wait(browser, lambda d: message.text == "not saved: the file exists")
    assert saved.read_bytes() == before
    browser.find_element(By.ID, "save").click()
    _wait(browser, lambda d: _alert(d)).accept()
    _wait(browser, lambda d: message.text == f"saved {saved}")
    np.testing.assert_array_equal(hn.read_image(saved),
                                  hn.normal_map(hn.read_image(path), strength=5.4))


def _alert(driver):
    try:
        return driver.switch_to.alert
    except Exception:
        return None


def test_dragging_moves_the_light_and_an_upload_replaces_the_image(browser, studio_page,
                                                                   tmp_path):
    server, _ = studio_page
    browser.get(server.url)
    _wait(browser, lambda d: _renders(d) >= 1)
    lit = browser.find_element(By.ID, "lit-view")
    before, count = lit.get_attribute("src"), _renders(browser)
    ActionChains(browser).move_to_element_with_offset(lit, 100, -100).click_and_hold() \
        .move_by_offset(20, -10).release().perform()
    _wait(browser, lambda d: _renders(d) > count and lit.get_attribute("src") != before)
    light = browser.execute_script("return state.view.light")
    assert light[0] > 0.5 and light[1] > 0.5  # toward the upper right
    # the command line is about the map: the light does not change it
    assert browser.find_element(By.ID, "command").text.endswith("pebbles.png")
    # the input panel can show the height the normals differentiate (filter_height)
    Select(browser.find_element(By.ID, "view-input")).select_by_value("height")
    shown = browser.find_element(By.ID, "input-view")
    _wait(browser, lambda d: shown.get_attribute("src").startswith("data:image/png"))
    from heightnorm.studio.api import stretch_to_grey
    height = hn.height_from_image(hn.read_image(studio_page[1]))
    np.testing.assert_array_equal(_png(browser, "input-view", tmp_path)[..., 0],
                                  stretch_to_grey(hn.filter_height(height)))

    image = np.random.default_rng(2).integers(0, 65536, (40, 24), dtype=np.uint16)
    upload = tmp_path / "up" / "tall height.png"
    upload.parent.mkdir()
    hn.write_image(upload, image)
    browser.find_element(By.ID, "file").send_keys(str(upload))
    info = browser.find_element(By.ID, "image-info")
    _wait(browser, lambda d: info.text.startswith("tall height.png: 24x40, 1 channel, uint16"))
    command = browser.find_element(By.ID, "command")
    _wait(browser, lambda d: command.text == "heightnorm normal 'tall height.png'")
    view = browser.find_element(By.ID, "normal-view")
    want = hn.normal_map(image)
    _wait(browser, lambda d: view.get_attribute("data-quality") == "full"
          and _png(d, "normal-view", tmp_path).shape == want.shape
          and np.array_equal(_png(d, "normal-view", tmp_path), want))


def test_page_shows_a_bad_upload_as_one_line(browser, studio_page, tmp_path):
    server, _ = studio_page
    browser.get(server.url)
    _wait(browser, lambda d: _renders(d) >= 1)
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"this is not a PNG")
    browser.find_element(By.ID, "file").send_keys(str(bad))
    message = browser.find_element(By.ID, "message")
    _wait(browser, lambda d: message.text.startswith("heightnorm: error: broken.png: "))
    assert "\n" not in message.text
