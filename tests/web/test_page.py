"""The page in a real browser: Debian's headless Chromium driven by Selenium through the system chromedriver.

Nothing downloads a browser (``SE_OFFLINE=true``, ``Service("/usr/bin/chromedriver")``); WebGL runs on
SwiftShader.  On failure the test saves a screenshot of the page and names it in the error.
"""

from __future__ import annotations

import io
import os
import secrets
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from tests.servers import unavailable

from .conftest import Server

CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


@pytest.fixture(scope="module")
def page_server(seeded_store, tmp_path_factory):
    """A service of its own over a copy of the seeded store (what other tests store does not reach it)."""
    folder = tmp_path_factory.mktemp("web-page")
    db = folder / "store.sqlite"
    shutil.copy(seeded_store, db)
    token = folder / "token"
    token.write_text(secrets.token_hex(24))
    srv = Server(db, folder / "state", token=token, args=("--jobs", "1"))
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser():
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        unavailable(
            "Debian's chromium and chromium-driver are not installed (apt-get install chromium chromium-driver)"
        )
    os.environ["SE_OFFLINE"] = "true"  # Selenium Manager must not download anything
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--enable-unsafe-swiftshader",
                "--use-angle=swiftshader", "--window-size=1400,1800", "--disable-gpu-sandbox"):  # fmt: skip
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    yield driver
    driver.quit()


def pixels(element) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(element.screenshot_as_png)).convert("RGB"), dtype=np.int16)


def coloured(img: np.ndarray) -> float:
    """Fraction of pixels with a clear colour (the colour map's reds and blues; not white, grey or black)."""
    return float(np.mean(img.max(axis=2) - img.min(axis=2) > 60))


def test_upload_matches_eigenfunctions_and_the_map_in_a_real_browser(page_server, browser, shapes, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    d = browser
    wait = WebDriverWait(d, 60)
    try:
        d.get(page_server.url + "/")
        wait.until(lambda d: "5 stored shapes" in d.find_element(By.ID, "collection").text)
        wait.until(lambda d: d.execute_script("return document.getElementById('map').data !== undefined"))
        # 1. upload the held-out copy through the page and wait for the matches table
        d.find_element(By.ID, "file").send_keys(str(shapes["held-out"]))
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#matches tbody tr"))
        first = d.find_element(By.CSS_SELECTOR, "#matches tbody tr").find_elements(By.TAG_NAME, "td")
        assert first[1].text == "ellipsoid-b.off" and first[5].text == "same"
        assert d.find_element(By.ID, "verdict").text.startswith("copy of ellipsoid-b.off")
        assert "held-out.off: done" in d.find_element(By.ID, "status").text
        # 2. the 3-D view draws (pixels, not only the element), and another eigenfunction draws differently
        view = d.find_element(By.ID, "view")
        wait.until(lambda d: len(Select(d.find_element(By.ID, "mode")).options) == 12)
        time.sleep(0.5)
        before = pixels(view)
        assert coloured(before) > 0.03, f"the 3-D view shows {coloured(before):.1%} coloured pixels"
        Select(d.find_element(By.ID, "mode")).select_by_value("4")
        time.sleep(0.8)
        after = pixels(view)
        changed = float(np.mean(np.abs(after - before).max(axis=2) > 40))
        assert coloured(after) > 0.03 and changed > 0.02, f"switching the eigenfunction changed {changed:.1%}"
        # 3. click torus-a's point on the map: that shape opens (its spectrum and nearest shapes)
        target = next(r.id for r in page_server.rows() if r.spectrum.source.endswith("torus-a.off"))
        x, y = d.execute_script(
            "const gd = document.getElementById('map'), t = gd._fullLayout;"
            "const i = gd.data[0].customdata.indexOf(arguments[0]);"
            "return [t.xaxis._offset + t.xaxis.l2p(gd.data[0].x[i]), t.yaxis._offset + t.yaxis.l2p(gd.data[0].y[i])];",
            target,
        )
        box = d.find_element(By.ID, "map")
        size = box.size
        ActionChains(d).move_to_element_with_offset(box, int(x - size["width"] / 2), int(y - size["height"] / 2)).pause(
            0.3
        ).click().perform()
        wait.until(lambda d: d.find_element(By.ID, "shape-name").text == "torus-a.off")
        assert d.find_element(By.ID, "shape-name").get_attribute("data-id") == str(target)
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#nearest tbody tr"))
        assert "no mesh is kept" in d.find_element(By.ID, "view-note").text  # stored by `db add`: spectra only
        severe = [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
        assert severe == [], severe  # no script error, no CSP violation
    except Exception as err:
        shot = tmp_path / "page-failure.png"
        d.save_screenshot(str(shot))
        raise AssertionError(f"{err} (screenshot: {shot})") from err
