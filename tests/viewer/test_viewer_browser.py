"""Real browser: headless Debian chromium (software WebGL: SwiftShader) renders every view of the viewer.

The tests wait for what they need: the tab's "rendering: ..." line (the page has probed its WebGL and
the server chose its scene), the text a GUI change produces, then a few painted frames of the page
(requestAnimationFrame), never a fixed sleep. The time from each click to its answer on the page is
printed (run with -s to see it), not asserted. DAVI_VIEWER_SHOTS=DIR keeps the screenshots.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from davi.viewer.app import SOFTWARE_FPS, ViewerApp
from davi.viewer.rms import RMS_CHANGE
from viewer_synthetic import open_case

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
VIEWPORT = {"width": 1200, "height": 800}
VIEW_CLIP = {"x": 0, "y": 160, "width": 840, "height": 620}   # 3D view, left of the GUI panel
ANSWER_MS = 60_000          # a generous bound on waiting; the measured times are printed

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install chromium)"),
]


@pytest.fixture
def served(case):
    scene, store, problems = open_case(case)
    app = ViewerApp(scene, store, problems, port=0).start()     # no --plain: the tab's WebGL decides
    yield app
    app.stop()


@pytest.fixture
def browser():
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield instance
        instance.close()


@pytest.fixture
def shots(tmp_path):
    folder = Path(os.environ.get("DAVI_VIEWER_SHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _painted(page, frames: int = 3) -> None:
    """Wait until the page has painted ``frames`` more animation frames (the scene drawn)."""
    page.evaluate("n => new Promise(done => { const f = k => k ? requestAnimationFrame(() => f(k - 1)) : done(); "
                  "f(n); })", frames)


def _open(browser, url):
    page = browser.new_page(viewport=VIEWPORT)
    t0 = time.perf_counter()
    page.goto(url)
    page.get_by_text("rendering: light scene").wait_for(timeout=ANSWER_MS)     # the ready signal
    _painted(page)
    print(f"\n[viewer timing] page ready (light scene chosen, painted): {time.perf_counter() - t0:.2f} s")
    return page


def _timed(page, what, act, answer):
    """Do ``act``, wait for the text ``answer`` and painted frames; print and return the seconds."""
    t0 = time.perf_counter()
    act()
    page.get_by_text(answer).first.wait_for(timeout=ANSWER_MS)
    shown = time.perf_counter() - t0
    _painted(page)
    seconds = time.perf_counter() - t0
    print(f"[viewer timing] {what}: {seconds:.2f} s (its text on the page after {shown:.2f} s, then painted)")
    return seconds


def _wait(predicate, timeout=30.0):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "the server did not see the change"
        time.sleep(0.05)


def _choose(page, current_prefix, option):
    page.locator(f"input[role='combobox'][value^='{current_prefix}']").click()
    page.get_by_role("option", name=option).click()


def _shot(page, path):
    """Screenshot of the 3D view as an (H, W, 3) array."""
    from PIL import Image

    page.screenshot(path=str(path), clip=VIEW_CLIP)
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def _changed_fraction(a, b):
    return float(np.mean(np.abs(a - b).max(axis=2) > 30))


def _not_washed_out(image, what):
    """The aircraft covers part of the view, and its pixels are shaded, not background white."""
    body = image[np.any(image < 235, axis=2)]
    assert len(body) > 0.03 * image.shape[0] * image.shape[1], f"{what}: almost nothing but background"
    luminance = body.mean(axis=1)
    assert np.median(luminance) < 200, f"{what}: washed out (median {np.median(luminance):.0f} of 255)"
    assert luminance.std() > 12, f"{what}: flat, unshaded ({luminance.std():.1f})"


def test_the_tab_probes_its_webgl_and_gets_the_light_scene(served, browser):
    page = _open(browser, served.url)
    (client,) = served.lighting.renderers
    assert "swiftshader" in served.lighting.renderers[client].lower()
    assert not served.lighting.full and served.lighting.software == {client}
    assert served.frame_period() == pytest.approx(1 / SOFTWARE_FPS)      # the animation slows for it
    page.get_by_text("SwiftShader").first.wait_for(timeout=ANSWER_MS)
    page.close()
    _wait(lambda: not served.lighting.software)
    assert served.frame_period() == pytest.approx(1 / served.fps)


def test_every_view_renders_and_answers_clicks(served, browser, shots):
    page = _open(browser, served.url)
    _timed(page, "pause the mode (checkbox)", lambda: page.get_by_label("play (paused: peak)").click(),
           "f = 3.100 Hz")
    served.panels.amplitude.value = 1.0
    mode1 = _shot(page, shots / "modes_1.png")
    _not_washed_out(mode1, "mode 1")
    _timed(page, "choose mode 4 (dropdown)", lambda: _choose(page, "1: 3.10 Hz", "4: 12.70 Hz"), "f = 12.700 Hz")
    mode4 = _shot(page, shots / "modes_4.png")
    assert _changed_fraction(mode1, mode4) > 0.01
    _timed(page, "view: run playback", lambda: _choose(page, "modes", "run playback"), "actuator forces, errors")
    _timed(page, "run: controller 1", lambda: _choose(page, "passive", "controller 1"), "play run")
    served.panels.run_time.value = 0.25
    run = _shot(page, shots / "run_playback.png")
    _not_washed_out(run, "run playback")
    _timed(page, "view: RMS map", lambda: _choose(page, "run playback", "RMS map"), "map (vertex RMS")
    rms = _shot(page, shots / "rms_abs.png")
    _not_washed_out(rms, "RMS map")
    assert _changed_fraction(mode4, rms) > 0.01
    bar = page.get_by_text("colour bar").first.bounding_box()
    assert bar is not None and bar["y"] + bar["height"] + 90 < VIEWPORT["height"], f"colour bar below the fold: {bar}"
    _timed(page, "RMS result: controller 1", lambda: _choose(page, "passive", "controller 1"),
           "as in the study table")
    _timed(page, "RMS show: change [dB]", lambda: _choose(page, "RMS acceleration", RMS_CHANGE), "dB, max")
    change = _shot(page, shots / "rms_change.png")
    _not_washed_out(change, "RMS change map")
    page.screenshot(path=str(shots / "page_rms_change.png"))      # the whole page: panel and colour bar


def test_two_tabs_render(served, browser, shots):
    pages = [_open(browser, served.url), _open(browser, served.url)]
    for i, page in enumerate(pages):
        _not_washed_out(_shot(page, shots / f"tab{i}.png"), f"tab {i}")
    served.panels.mode.value = "2: 5.40 Hz — synthetic mode 2"
    for page in pages:
        page.get_by_text("f = 5.400 Hz").wait_for(timeout=ANSWER_MS)
