"""The README's screenshot of the page: a store of real meshes, a disguised copy uploaded through the page.

    python examples/web_screenshot.py [--out examples/figures/web-page.png]

Stores six meshes of ``../shared/data/meshes`` (P2, k = 20, with error estimates, as ``db add`` does),
serves them, uploads a rotated, moved and renumbered copy of ``cow.off`` through the page in headless
Chromium, waits for the verdict, opens the second eigenfunction and saves the page.  Needs the ``web``
extra, selenium, and Debian's chromium and chromium-driver.
"""

from __future__ import annotations

import argparse
import os
import secrets
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.web.conftest import Server, disguised, write_off  # noqa: E402

from shapedna.cli.main import main as cli  # noqa: E402
from shapedna.geometry.mesh_files import read_mesh  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "meshes"
MESHES = ("cow", "fandisk", "3torus", "knot1", "sphere966", "hand")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "examples" / "figures" / "web-page.png")
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="shapedna-web-shot-"))
    db = folder / "parts.sqlite"
    assert cli(["db", "add", *(str(DATA / f"{m}.off") for m in MESHES), "--db", str(db), "-k", "20", "-p", "2"]) == 0
    mesh = read_mesh(DATA / "cow.off")
    copy = write_off(folder / "suspect.off", *disguised(mesh.points, mesh.cells))
    token = folder / "token"
    token.write_text(secrets.token_hex(24))
    server = Server(db, folder / "state", token=token)
    os.environ["SE_OFFLINE"] = "true"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--enable-unsafe-swiftshader",
                "--window-size=1400,1560"):  # fmt: skip
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    try:
        driver.get(server.url + "/")
        wait = WebDriverWait(driver, 120)
        wait.until(lambda d: "stored shapes" in d.find_element(By.ID, "collection").text)
        driver.find_element(By.ID, "degree").send_keys("2")
        driver.find_element(By.ID, "file").send_keys(str(copy))
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#matches tbody tr"))
        Select(driver.find_element(By.ID, "mode")).select_by_value("2")
        time.sleep(1.5)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(args.out))
        print(f"{driver.find_element(By.ID, 'verdict').text}; wrote {args.out}")
    finally:
        driver.quit()
        server.stop()


if __name__ == "__main__":
    main()
