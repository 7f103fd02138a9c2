"""The report in a real browser: Debian's Chromium, headless, driven by Playwright's sync API.

Loads ``report.html`` from a ``decoupled-rrr reproduce`` run (the shared run of ``test_report``) and
checks what a reader sees: no console error, no network request other than the file itself and
its data: URIs, every image decoded (naturalWidth > 0), the animation really animating (the GIF
has many frames, and two screenshots of the <img> taken apart in time differ), and a
screenshot of the page (``report-screenshot.png`` beside the report, for a human to look at).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest

from reproduce_run import reproduced  # noqa: F401  (fixture)

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} is missing (Debian package 'chromium'; "
                                                            "`make install-test` installs it as root)"),
]


@pytest.fixture(scope="module")
def page_visit(reproduced):
    """Open the report once; record console messages, page errors and every request."""
    sync_api = pytest.importorskip("playwright.sync_api")
    report = reproduced.output / "report.html"
    url = report.resolve().as_uri()
    console, errors, requests, failed = [], [], [], []
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            context = browser.new_context(viewport={"width": 1200, "height": 900}, offline=True)
            page = context.new_page()
            page.on("console", lambda m: console.append((m.type, m.text)))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.on("requestfailed", lambda r: failed.append(r.url))
            page.goto(url, wait_until="load")
            page.wait_for_function("Array.from(document.images).every(i => i.complete)", timeout=20000)
            images = page.evaluate(
                "Array.from(document.images).map(i => ({id: i.id, complete: i.complete, w: i.naturalWidth,"
                " h: i.naturalHeight, src: i.src.slice(0, 30)}))")
            # the animation: two screenshots of the <img>, 1.5 s apart (the GIF plays at ~12 fps; a canvas
            # would not do: drawImage of an animated image draws its first frame, by the HTML spec)
            anim = page.locator("#img-animation")
            anim.scroll_into_view_if_needed()
            first = anim.screenshot()
            page.wait_for_timeout(1500)
            second = anim.screenshot()
            frame_count = page.evaluate(
                "(async () => { if (typeof ImageDecoder === 'undefined') return null;"
                " const i = document.getElementById('img-animation');"
                " const b = Uint8Array.from(atob(i.src.split(',')[1]), c => c.charCodeAt(0));"
                " const d = new ImageDecoder({data: b, type: 'image/gif'}); await d.tracks.ready;"
                " return d.tracks.selectedTrack.frameCount; })()")
            page.evaluate("window.scrollTo(0, 0)")
            shot = reproduced.output.parent / "report-screenshot.png"
            page.screenshot(path=str(shot), full_page=False)
            full = reproduced.output.parent / "report-screenshot-full.png"
            page.screenshot(path=str(full), full_page=True)
            title = page.title()
            verdict = page.inner_text("#verdict")
        finally:
            browser.close()
    return dict(url=url, console=console, errors=errors, requests=requests, failed=failed, images=images,
                first=first, second=second, frame_count=frame_count, shot=shot, full=full, title=title,
                verdict=verdict)


def test_no_console_errors(page_visit):
    bad = [(t, m) for t, m in page_visit["console"] if t in ("error", "warning")]
    assert bad == [], bad
    assert page_visit["errors"] == []


def test_no_network_requests(page_visit):
    others = [u for u in page_visit["requests"] if u != page_visit["url"] and not u.startswith("data:")]
    assert others == []
    assert page_visit["failed"] == []
    assert page_visit["requests"][0] == page_visit["url"]


def test_every_image_is_shown(page_visit):
    images = page_visit["images"]
    ids = {i["id"] for i in images}
    for stem in ("fig2a", "fig2b", "fig3a", "fig3b", "fig_optimal", "robot_start", "robot_singular_1",
                 "robot_singular_2"):
        assert f"img-{stem}" in ids
    assert "img-animation" in ids
    for i in images:
        assert i["complete"] and i["w"] > 0 and i["h"] > 0, i
        assert i["src"].startswith("data:image/")


def test_animation_plays(page_visit):
    from PIL import Image

    def decode(png):
        return Image.open(io.BytesIO(png)).convert("RGB")

    a, b = decode(page_visit["first"]), decode(page_visit["second"])
    assert a.size == b.size and a.size[0] > 0
    assert a.tobytes() != b.tobytes(), "the animation shows the same frame 1.5 s apart"
    if page_visit["frame_count"] is not None:  # WebCodecs' ImageDecoder, when the browser has it
        assert page_visit["frame_count"] > 1


def test_page_content_and_screenshot(page_visit):
    from PIL import Image

    assert "reproduced" in page_visit["title"]
    assert "Case 2" in page_visit["verdict"]
    shot = Image.open(page_visit["shot"])
    assert shot.size == (1200, 900)
    # not a blank page: many distinct colours in the visible part
    assert len(shot.convert("RGB").getcolors(maxcolors=1 << 20) or []) > 50
    assert Image.open(page_visit["full"]).size[1] > 3000
