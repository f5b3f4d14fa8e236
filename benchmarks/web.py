"""The web service's speed: the page's first load, a query through the API against the library call, the map.

    python benchmarks/web.py [--runs 7] [--out benchmarks/results/web.md]

Stores of exact rectangle spectra (k = 50, distinct side ratios) stand in for collections: 1,000 shapes
for the page and the query, 10,000 for the map.  Each measure runs ``--runs`` times and reports the
median and the spread.  The page's load is timed twice: by HTTP (every file the page fetches at load,
on a fresh connection) and in headless Chromium (from navigation until the map is drawn).  The query
compares ``GET /api/v1/shapes/{id}/nearest`` with ``store.query`` of the same spectrum in this process,
both warm.  Needs the ``web`` extra, httpx, and for the browser Debian's chromium and chromium-driver.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.web.conftest import Server  # noqa: E402

from shapedna.geometry.known_spectra import rectangle_eigenvalues  # noqa: E402
from shapedna.solve import Spectrum  # noqa: E402
from shapedna.store import open_store  # noqa: E402

PAGE_UP = "return document.getElementById('collection').textContent.includes('stored shapes')"
MAP_DRAWN = "const m = document.getElementById('map'); return !!(m.data && m.data.length)"
PAGE_FILES = ("/", "/static/app.css", "/static/app.js", "/static/plotly.min.js", "/api/v1/health", "/api/v1/map")


def make_store(path: Path, n: int, k: int = 50) -> Path:
    rng = np.random.default_rng(n)
    sides = np.sort(rng.uniform(1.0, 6.0, n))
    with open_store(path) as db:
        db.add_many(
            Spectrum(rectangle_eigenvalues(1.0, b, k, bc="neumann"), 1, 10 * k, "neumann", b, source=f"rect-{b:.6f}",
                     source_hash=f"rect-{i}") for i, b in enumerate(sides)
        )  # fmt: skip
    return path


def spread(times: list[float]) -> str:
    ms = [1000 * t for t in times]
    return f"{statistics.median(ms):.1f} ms (min {min(ms):.1f}, max {max(ms):.1f}, n = {len(ms)})"


def page_by_http(server: Server, runs: int) -> list[float]:
    import httpx

    out = []
    for _ in range(runs):
        with httpx.Client(base_url=server.url) as client:
            t = time.perf_counter()
            for path in PAGE_FILES:
                assert client.get(path).status_code == 200
            out.append(time.perf_counter() - t)
    return out


def page_in_browser(server: Server, runs: int) -> tuple[list[float], list[float]] | None:
    """Seconds from navigation until the page is up (its text, the collection's size: it takes an upload), and
    until the map is drawn (plotly.js loaded and run, the map fetched and plotted); a fresh browser each time."""
    if not Path("/usr/bin/chromedriver").exists():
        return None
    os.environ["SE_OFFLINE"] = "true"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--enable-unsafe-swiftshader"):
        options.add_argument(arg)
    up, drawn = [], []
    for _ in range(runs):  # nothing cached
        driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
        try:
            t = time.perf_counter()
            driver.get(server.url + "/")
            WebDriverWait(driver, 30, poll_frequency=0.01).until(lambda d: d.execute_script(PAGE_UP))
            up.append(time.perf_counter() - t)
            WebDriverWait(driver, 30, poll_frequency=0.01).until(lambda d: d.execute_script(MAP_DRAWN))
            drawn.append(time.perf_counter() - t)
        finally:
            driver.quit()
    return up, drawn


def query_overhead(server: Server, db_path: Path, runs: int) -> tuple[list[float], list[float]]:
    with open_store(db_path, readonly=True) as db:
        rows = db.all()
        picks = [rows[i] for i in np.linspace(0, len(rows) - 1, runs).astype(int)]
        db.query(picks[0].spectrum, top=6)  # warm: the query matrix read
        lib = []
        for row in picks:
            t = time.perf_counter()
            db.query(row.spectrum, top=6)
            lib.append(time.perf_counter() - t)
    server.client.get(f"/api/v1/shapes/{picks[0].id}/nearest", params={"n": 5})  # warm
    api = []
    for row in picks:
        t = time.perf_counter()
        r = server.client.get(f"/api/v1/shapes/{row.id}/nearest", params={"n": 5})
        api.append(time.perf_counter() - t)
        assert r.status_code == 200
    return lib, api


def map_times(server: Server, runs: int) -> tuple[float, list[float]]:
    t = time.perf_counter()
    first = server.client.get("/api/v1/map", timeout=300).json()
    cold = time.perf_counter() - t
    assert first["cached"] is False and len(first["ids"]) == 10_000, first.get("notes")
    warm = []
    for _ in range(runs):
        t = time.perf_counter()
        assert server.client.get("/api/v1/map").json()["cached"] is True
        warm.append(time.perf_counter() - t)
    return cold, warm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "web.md")
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="shapedna-web-bench-"))
    small = make_store(folder / "store-1k.sqlite", 1000)
    large = make_store(folder / "store-10k.sqlite", 10_000)
    lines = [f"# Web service ({time.strftime('%Y-%m-%d')}, {platform.node()}, {os.cpu_count()} cores, "
             f"load {os.getloadavg()[0]:.2f})", ""]  # fmt: skip
    server = Server(small, folder / "state-1k", token=None)
    try:
        http = page_by_http(server, args.runs)
        browser = page_in_browser(server, args.runs)
        lib, api = query_overhead(server, small, 3 * args.runs)
    finally:
        server.stop()
    server = Server(large, folder / "state-10k", token=None)
    try:
        cold, warm = map_times(server, args.runs)
    finally:
        server.stop()
    over = [a - b for a, b in zip(api, lib, strict=True)]
    lines += [
        "| measure (store of 1,000 shapes unless said) | time | target |",
        "| --- | --- | --- |",
        f"| page's first load by HTTP ({len(PAGE_FILES)} requests, plotly.js 4.8 MB) | {spread(http)} | < 1 s |",
        f"| page's first load in headless Chromium (navigation → page up: text, collection size, upload) | "
        f"{spread(browser[0]) if browser else 'no chromium'} | < 1 s |",
        f"| … until the map of the 1,000 is drawn (plotly.js 4.8 MB run, the map fetched and plotted) | "
        f"{spread(browser[1]) if browser else 'no chromium'} | |",
        f"| nearest 5 by the library (`store.query`, warm) | {spread(lib)} | |",
        f"| nearest 5 through the API (`GET /api/v1/shapes/ID/nearest`, warm) | {spread(api)} | |",
        f"| API above the library (paired) | {spread(over)} | < 30 ms |",
        f"| map of 10,000 shapes, first request (PCA) | {1000 * cold:.0f} ms | < 2 s |",
        f"| map of 10,000 shapes, cached | {spread(warm)} | |",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
