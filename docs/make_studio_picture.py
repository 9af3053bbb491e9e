"""Take the README's screenshot of ``heightnorm studio`` (docs/studio.png) in headless Chromium.

    python docs/make_studio_picture.py

Needs Debian's ``chromium`` and ``chromium-driver`` and selenium (the ``test`` extra). The page
opens the bundled brick photo, moves the strength slider to 4 and the blur to 1 as a user
would, drags the light to the upper right, waits for the full-resolution result, and saves the
page (1360x900) halved to 680x450 pixels.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from selenium import webdriver
from selenium.webdriver.chrome.service import Service as ChromeService
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import WebDriverWait

import heightnorm as hn
from heightnorm.studio.api import Studio, downscale
from heightnorm.studio.server import StudioServer

HERE = Path(__file__).resolve().parent
SIZE = (1360, 900)


def main() -> int:
    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        print("needs chromium and chromedriver (apt-get install chromium chromium-driver)",
              file=sys.stderr)
        return 1
    folder = Path(tempfile.mkdtemp())
    image = folder / "brick.png"
    shutil.copy(HERE.parent / "examples" / "brick.png", image)
    os.chdir(folder)  # Save would write into ./normals (the page says so)
    studio = Studio(out_dir="normals")
    studio.load_file(image, name="examples/brick.png")
    server = StudioServer(studio)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                     f"--window-size={SIZE[0]},{SIZE[1]}", "--force-device-scale-factor=1"):
        options.add_argument(argument)
    browser = webdriver.Chrome(options=options,
                               service=ChromeService(executable_path=driver_path))
    try:
        browser.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
            "width": SIZE[0], "height": SIZE[1], "deviceScaleFactor": 1, "mobile": False})
        browser.get(server.url)
        wait = WebDriverWait(browser, 60, poll_frequency=0.05)
        wait.until(lambda d: d.find_element(By.ID, "lit-view").get_attribute("src"))
        browser.find_element(By.ID, "c-strength").send_keys(*[Keys.ARROW_LEFT] * 40)
        browser.find_element(By.ID, "c-blur").send_keys(*[Keys.ARROW_RIGHT] * 10)
        lit = browser.find_element(By.ID, "lit-view")
        ActionChains(browser).move_to_element_with_offset(lit, 90, -90).click_and_hold() \
            .move_by_offset(10, -10).release().perform()
        command = browser.find_element(By.ID, "command")
        wait.until(lambda d: command.text.endswith("--strength 4 --blur 1"))
        time.sleep(1.5)  # the full-resolution result follows the last move
        wait.until(lambda d: d.find_element(By.ID, "normal-view")
                   .get_attribute("data-quality") == "full")
        browser.execute_script("document.getElementById('controls').scrollTop = 0")
        shot = folder / "shot.png"
        browser.save_screenshot(str(shot))
    finally:
        browser.quit()
        server.shutdown()
        studio.close()
    pixels = hn.read_image(shot)[..., :3]
    small, _ = downscale(pixels, max(pixels.shape[:2]) // 2)
    output = HERE / "studio.png"
    hn.write_image(output, np.ascontiguousarray(small), overwrite=True, srgb=True,
                   png_compression=9)
    os.chdir(HERE)
    shutil.rmtree(folder, ignore_errors=True)
    print(output, small.shape[1], "x", small.shape[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
