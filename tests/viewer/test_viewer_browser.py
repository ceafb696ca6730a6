"""Real browser: headless Debian chromium renders the viewer, GUI changes change the pixels."""
from __future__ import annotations

import os
import time

import numpy as np
import pytest

from davi.viewer.app import ViewerApp
from davi.viewer.artifacts import load_results_dir, load_scene

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
VIEW_CLIP = {"x": 0, "y": 160, "width": 840, "height": 620}   # 3D view, left of the GUI panel

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install chromium)"),
]


@pytest.fixture
def served(case):
    scene = load_scene(case[0])
    results, problems = load_results_dir(case[1], scene)
    app = ViewerApp(scene, results, problems, port=0, plain=True).start()
    yield app
    app.stop()


@pytest.fixture
def browser():
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield instance
        instance.close()


def _open(browser, url):
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    page.goto(url)
    page.wait_for_selector("canvas", timeout=60_000)
    page.get_by_text("f = 3.100 Hz").wait_for(timeout=60_000)
    return page


def _shot(page, path):
    """Screenshot of the 3D view as an (H, W, 3) array, after a settled repaint."""
    from PIL import Image

    time.sleep(1.5)
    page.screenshot(path=str(path), clip=VIEW_CLIP)
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def _changed_fraction(a, b):
    return float(np.mean(np.abs(a - b).max(axis=2) > 30))


def _choose(page, current_prefix, option):
    page.locator(f"input[role='combobox'][value^='{current_prefix}']").click()
    page.get_by_role("option", name=option).click()


def _wait(predicate, timeout=10.0):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "the server did not see the GUI change"
        time.sleep(0.05)


def test_modes_and_rms_render(served, browser, tmp_path):
    page = _open(browser, served.url)
    page.get_by_label("play (paused: peak)").click()          # pause: peak deflection
    _wait(lambda: not served.state.playing)
    served.panels.amplitude.value = 1.0
    mode1 = _shot(page, tmp_path / "mode1.png")
    assert mode1.std() > 5, "blank canvas"
    _choose(page, "1: 3.10 Hz", "4: 12.70 Hz")
    _wait(lambda: served.state.mode == 3)
    page.get_by_text("f = 12.700 Hz").wait_for(timeout=10_000)
    mode4 = _shot(page, tmp_path / "mode4.png")
    assert _changed_fraction(mode1, mode4) > 0.01
    _choose(page, "modes", "RMS map")
    _wait(lambda: served.state.view == "RMS map")
    rms = _shot(page, tmp_path / "rms.png")
    assert _changed_fraction(mode4, rms) > 0.01
    page.get_by_text("colour bar").wait_for(timeout=10_000)


def test_two_tabs_render(served, browser, tmp_path):
    pages = [_open(browser, served.url), _open(browser, served.url)]
    shots = [_shot(page, tmp_path / f"tab{i}.png") for i, page in enumerate(pages)]
    for shot in shots:
        assert shot.std() > 5, "blank canvas"
        # the fuselage grey is on screen in both tabs
        assert np.mean(np.all(np.abs(shot - [150, 155, 160]) < 60, axis=2)) > 0.02
    served.panels.mode.value = "2: 5.40 Hz — synthetic mode 2"
    for page in pages:
        page.get_by_text("f = 5.400 Hz").wait_for(timeout=10_000)
