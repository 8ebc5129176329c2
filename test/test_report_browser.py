"""The diagnosis HTML of the sample bags opened in a real browser (Debian's headless chromium,
driven through chromium-driver by selenium): no console error, every plot image decodes, a run
named with ``<`` and ``&`` is shown literally (not parsed as markup), and the page is not blank.

scripts/bootstrap.sh installs chromium and chromium-driver when they are missing (as root).
"""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
ODD = "tire_a_6000N_0.05mps<i>x&y"  # a user's file name with markup characters
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,2000",
)


def _browser_or_fail() -> tuple[str, str]:
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium and driver:
        return chromium, driver
    if os.geteuid() == 0:
        pytest.fail("chromium / chromedriver missing although `make setup` runs as root and installs them")
    pytest.skip("chromium / chromedriver not installed and not root (scripts/bootstrap.sh installs them as root)")


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bags = tmp_path_factory.mktemp("bags")
    for b in sorted((ROOT / "bags").glob("*.mcap")):
        name = f"{ODD}.mcap" if b.stem == "tire_a_6000N_0.05mps" else b.name
        shutil.copy(b, bags / name)
    out = tmp_path_factory.mktemp("out") / "diagnosis.html"
    rc = main(
        [
            "diagnose",
            *map(str, sorted(bags.glob("*.mcap"))),
            "--params",
            str(ROOT / "config/tire_a.yaml"),
            "--html",
            str(out),
            "--quick",
        ]
    )
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    chromium, driver_path = _browser_or_fail()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for f in CHROMIUM_FLAGS:
        opts.add_argument(f)
    opts.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        yield drv
    finally:
        drv.quit()


@pytest.mark.slow
def test_report_in_a_real_browser_has_no_console_error_and_every_plot_decodes(report: Path, browser) -> None:  # type: ignore[no-untyped-def]
    browser.get(report.as_uri())
    severe = [e for e in browser.get_log("browser") if e.get("level") == "SEVERE"]
    assert severe == [], f"console errors: {severe}"
    n_img = browser.execute_script("return document.images.length")
    assert n_img >= 5, f"expected the report's plots, found {n_img} images"
    decoded = browser.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "Promise.allSettled(Array.from(document.images).map(i => i.decode()))"
        ".then(rs => done(rs.map((r, k) => r.status === 'fulfilled' && document.images[k].naturalWidth > 0)));"
    )
    assert decoded == [True] * n_img, f"images that do not decode: {[k for k, ok in enumerate(decoded) if not ok]}"


@pytest.mark.slow
def test_report_shows_a_run_named_with_markup_characters_literally(report: Path, browser) -> None:  # type: ignore[no-untyped-def]
    browser.get(report.as_uri())
    text = browser.execute_script("return document.body.innerText")
    assert ODD in text, "the run name with '<' and '&' is not shown literally"
    # had the name been pasted raw, '<i>' would have become an element
    assert browser.execute_script("return document.getElementsByTagName('i').length") == 0
    assert text.count(ODD) >= 3  # the run list, the signature table, the folds table


@pytest.mark.slow
def test_report_screenshot_is_not_blank(report: Path, browser) -> None:  # type: ignore[no-untyped-def]
    from matplotlib.image import imread

    browser.get(report.as_uri())
    png = browser.get_screenshot_as_png()
    img = imread(io.BytesIO(png), format="png")[..., :3]
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(np.round(flat * 255).astype(np.int16), axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    differ = float(np.mean(np.any(np.abs(np.round(flat * 255) - background) > 8, axis=1)))
    assert differ >= 0.01, f"only {100 * differ:.2f} % of the screenshot differs from the background"
