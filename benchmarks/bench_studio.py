"""heightnorm studio's latency per image size, through the real HTTP server on 127.0.0.1.

For each image size (a smooth random height plus noise, 8-bit RGB, as a photo would be):

- draft: one ``/api/render`` round trip while a slider moves (the map of the copy at most
  512 px on its longest side, a 256x256 lit sphere, both PNGs, JSON), median and 90th
  percentile of RUNS requests whose strength changes each time (so nothing is cached);
- full: the same at full resolution (the map of the whole image, a 512x512 lit sphere, the
  map's PNG at most 1024 px); the page asks for it when the slider stops;
- slider: a simulated slider sending 60 events per second for SECONDS, through the page's
  latest-wins loop (one request in flight, the newest settings wait, older ones are dropped):
  the updates per second the user sees.

With ``--browser`` (Debian's chromium + chromium-driver, selenium), the same slider runs in the
real page in headless Chromium: a 60 Hz ``input`` event on the strength slider for SECONDS, and
the updates the page shows per second (its own loop: requests, JSON, PNG decoding).

The baseline, timed in the same run, is the bare library call a draft makes (``normal_map`` of
the draft copy + ``render_preview`` at 256, the albedo at 256), so ``draft / library`` is what
the server, PNG encoding and HTTP add.

    python benchmarks/bench_studio.py [--sizes 512,1024,2048,4096] [--runs 15] [--browser]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import platform
import statistics
import tempfile
import threading
import time

import numpy as np

import heightnorm as hn
from heightnorm.studio.api import LIT_SIZES, Studio, downscale
from heightnorm.studio.server import StudioServer


def photo_like(size: int, rng) -> np.ndarray:
    """A smooth random surface (sum of a few waves) plus pixel noise, as 8-bit RGB."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / size
    height = np.zeros((size, size), np.float32)
    for k in range(6):
        fx, fy, phase = rng.uniform(1, 12, 2).tolist() + [rng.uniform(0, 6.3)]
        height += np.sin(2 * np.pi * (fx * x + fy * y) + phase) / (k + 1)
    height = (height - height.min()) / (np.ptp(height) + 1e-6)
    height += rng.normal(0, 0.03, height.shape).astype(np.float32)
    grey = np.clip(height * 255 + 0.5, 0, 255).astype(np.uint8)
    return np.repeat(grey[..., None], 3, axis=2)


class Client:
    def __init__(self, server: StudioServer):
        self.server = server
        self.connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=300)

    def render(self, strength: float, quality: str) -> dict:
        body = json.dumps({"settings": {"strength": strength}, "quality": quality,
                           "view": {"shape": "sphere", "albedo": "input"}})
        self.connection.request("POST", f"/api/render?token={self.server.token}", body=body,
                                headers={"Content-Type": "application/json"})
        response = self.connection.getresponse()
        data = response.read()
        if response.status != 200:
            raise RuntimeError(data.decode())
        return json.loads(data)


def timed(work, runs: int) -> list[float]:
    times = []
    for k in range(runs):
        t0 = time.perf_counter()
        work(k)
        times.append((time.perf_counter() - t0) * 1e3)
    return times


def slider(client: Client, seconds: float) -> tuple[float, int, int]:
    """Events at 60 Hz, latest wins, one request in flight: (updates per second, dropped,
    sent)."""
    pending = {"value": None, "sent": 0}
    lock = threading.Condition()
    stop = time.perf_counter() + seconds

    def events():
        k = 0
        while time.perf_counter() < stop:
            with lock:
                pending["value"] = 4.0 + (k % 80) * 0.05
                pending["sent"] += 1
                lock.notify()
            k += 1
            time.sleep(1 / 60)

    thread = threading.Thread(target=events, daemon=True)
    thread.start()
    done = 0
    t0 = time.perf_counter()
    while time.perf_counter() < stop:
        with lock:
            while pending["value"] is None and time.perf_counter() < stop:
                lock.wait(0.05)
            value, pending["value"] = pending["value"], None
        if value is None:
            break
        client.render(value, "draft")
        done += 1
    elapsed = time.perf_counter() - t0
    thread.join()
    return done / elapsed, pending["sent"] - done, pending["sent"]


_PAGE_SLIDER = """
const [seconds, done] = arguments;
const slider = document.getElementById("c-strength");
const count = () => Number(document.body.dataset.renders || 0);
const start = count();
let k = 0;
const t0 = performance.now();
const timer = setInterval(() => {
  slider.value = 4 + (k++ % 80) * 0.05;
  slider.dispatchEvent(new Event("input", { bubbles: true }));
  if (performance.now() - t0 > seconds * 1000) {
    clearInterval(timer);
    done([count() - start, (performance.now() - t0) / 1000, k]);
  }
}, 1000 / 60);
"""


def page_slider(server: StudioServer, seconds: float):
    """Updates per second the real page shows while its slider moves (headless Chromium)."""
    import shutil

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service as ChromeService
    from selenium.webdriver.support.ui import WebDriverWait
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,900"):
        options.add_argument(argument)
    browser = webdriver.Chrome(options=options, service=ChromeService(
        executable_path=shutil.which("chromedriver")))
    try:
        browser.get(server.url)
        WebDriverWait(browser, 120).until(lambda d: d.execute_script(
            "return Number(document.body.dataset.renders || 0)") >= 1)
        browser.set_script_timeout(seconds + 60)
        renders, elapsed, events = browser.execute_async_script(_PAGE_SLIDER, seconds)
        return renders / elapsed, events
    finally:
        browser.quit()


def stats(times: list[float]) -> str:
    times = sorted(times)
    p90 = times[min(len(times) - 1, int(round(0.9 * (len(times) - 1))))]
    return f"{statistics.median(times):7.1f} {p90:7.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="512,1024,2048,4096")
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--device", default=None)
    ap.add_argument("--browser", action="store_true",
                    help="also move the slider in the real page (headless Chromium)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    rng = np.random.default_rng(0)
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if "model name" in line)
    except (OSError, StopIteration):
        pass
    print(f"CPU: {cpu}, {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}; "
          f"device {hn.cl.runtime.get_runtime(args.device).device.name.strip()}")
    print(f"lit preview: draft {LIT_SIZES['draft']}^2, full {LIT_SIZES['full']}^2 (sphere, "
          f"the image as albedo); times in ms (median, p90 of {args.runs})")
    print(f"{'image':>10} {'library':>15} {'draft':>15} {'ratio':>6} {'full':>15} "
          f"{'slider upd/s':>12} {'dropped/sent':>12}"
          + (f" {'page upd/s':>10}" if args.browser else ""))
    folder = tempfile.mkdtemp()
    for size in sizes:
        image = photo_like(size, rng)
        path = os.path.join(folder, f"photo{size}.png")
        hn.write_image(path, image, overwrite=True)
        studio = Studio(device=args.device)
        studio.load_file(path)
        server = StudioServer(studio)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        client = Client(server)
        try:
            draft, scale = downscale(image, 512)
            side = LIT_SIZES["draft"]

            albedo = downscale(draft, side)[0]

            def library(k, draft=draft, scale=scale, side=side, albedo=albedo):
                packed = hn.normal_map(draft, strength=(3.0 + 0.01 * k) * scale,
                                       device=args.device)
                hn.render_preview(packed, albedo=albedo, shape="sphere", size=(side, side),
                                  float_encoding="packed", device=args.device)

            client.render(2.0, "draft")  # warm-up: kernels built, first buffers
            client.render(2.0, "full")
            library(0)
            lib_t, draft_t = [], []
            for k in range(args.runs):  # interleaved A/B
                lib_t += timed(library, 1)
                draft_t += timed(lambda _k, k=k, c=client: c.render(3.0 + 0.01 * k, "draft"), 1)
            full_runs = max(3, args.runs // 3) if size >= 2048 else args.runs
            full_t = timed(lambda k, c=client: c.render(5.0 + 0.01 * k, "full"), full_runs)
            rate, dropped, sent = slider(client, args.seconds)
            ratio = statistics.median(draft_t) / statistics.median(lib_t)
            page = ""
            if args.browser:
                page_rate, _ = page_slider(server, args.seconds)
                page = f" {page_rate:10.1f}"
            print(f"{size:>5}^2 px {stats(lib_t)} {stats(draft_t)} {ratio:6.2f} "
                  f"{stats(full_t)} {rate:12.1f} {dropped:4d}/{sent:<4d}{page}", flush=True)
        finally:
            client.connection.close()
            server.shutdown()
            server.server_close()
            studio.close()
            os.unlink(path)
    os.rmdir(folder)


if __name__ == "__main__":
    main()
