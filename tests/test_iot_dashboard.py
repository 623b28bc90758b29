"""The web dashboard in a real browser (Debian's Chromium driven by Playwright), against the
whole system of ``hotcold demo`` on loopback: sign in with a token, see the vital signs and
the floor plan update live; the screenshot is kept in tests/artifacts/dashboard.png."""

from __future__ import annotations

import math
import os
import re
import shutil
import threading
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"

# CI installs Debian's Chromium and sets HOTCOLD_REQUIRE_BROWSER=1: there a missing browser
# fails the test instead of skipping it
pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists() and os.environ.get("HOTCOLD_REQUIRE_BROWSER") != "1",
    reason="no system Chromium",
)


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    pytest.importorskip("playwright.sync_api")
    from hotcold.iot.demo import Demo

    d = Demo(3, http=("127.0.0.1", 0), events="fall@3", workdir=tmp_path_factory.mktemp("demo"))
    d.start()
    # the robot's loop ends by its duration; the rest stops with the fixture
    threading.Thread(target=d.follower.run, args=(40.0,), daemon=True).start()
    yield d
    d.stop()


@pytest.fixture(scope="module")
def page():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield browser.new_page(viewport={"width": 1400, "height": 1150})
        browser.close()


def test_a_wrong_token_is_refused(system, page):
    page.goto(system.url)
    page.fill("#token", "hct_" + "x" * 43)
    page.click("button[type=submit]")
    page.wait_for_function("document.getElementById('login-error').textContent.length > 0")
    assert "not accepted" in page.inner_text("#login-error")
    assert page.is_visible("#login")


def test_signed_in_the_dashboard_shows_live_vitals_and_the_floor_plan(system, page):
    page.goto(system.url)
    page.fill("#token", system.token)
    page.click("button[type=submit]")
    page.wait_for_selector("#login.hidden", state="attached", timeout=10_000)
    page.wait_for_function(
        "document.querySelector('#services .svc-name')?.textContent === 'robot-node'",
        timeout=15_000,
    )
    # live: the packet counter and the sequence number keep growing
    page.wait_for_function("Number(document.getElementById('f-count').textContent) >= 3",
                           timeout=15_000)  # fmt: skip
    seq1 = int(page.inner_text("#f-seq"))
    # two packets (1 s at 2 Hz); the bound allows for a machine under load (two CPU hogs)
    page.wait_for_function(f"Number(document.getElementById('f-seq').textContent) >= {seq1 + 2}",
                           timeout=20_000)  # fmt: skip
    heart = page.inner_text("#v-heart_rate_bpm .vital-value")
    assert re.fullmatch(r"\d{2,3}\s*bpm", heart.strip()), heart
    assert page.inner_text("#conn") == "live stream"
    assert page.inner_text("#freshness") == "live"
    # the node reports both positions: the plan shows them and their distance
    page.wait_for_function(
        "document.getElementById('distance').textContent.startsWith('robot')", timeout=5_000
    )
    text = page.inner_text("#distance")
    shown, rx, ry, px, py = map(float, re.findall(r"-?\d+\.\d", text))
    assert shown == pytest.approx(math.hypot(rx - px, ry - py), abs=0.15), text
    # the fall (at 3 s) lays the person prone: the body position card says so
    page.wait_for_function(
        "document.querySelector('#v-body_position .vital-value').textContent.startsWith('prone')",
        timeout=15_000,
    )
    page.wait_for_timeout(5_000)  # let the plots fill before the picture
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "dashboard.png"), full_page=True)
    assert (ARTIFACTS / "dashboard.png").stat().st_size > 10_000
