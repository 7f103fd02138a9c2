"""The report in a real browser: Debian's Chromium, headless, driven by Playwright's sync API.

Loads ``report.html`` from a ``decoupled-rrr reproduce`` run (the shared run of ``test_report``) and
checks what a reader sees: no console error, no network request other than the file itself, every
inline figure laid out, the player working (play advances the frame, the slider at a singular
instant shows the singular configuration, each plan selectable), a phone-width viewport (390 px)
without horizontal overflow, and the figures' full-size view. Screenshots at 1280 px and 390 px
are saved into the test's temporary folder (``screenshots/``), for a human to look at.
"""

from __future__ import annotations

import os

import pytest
from reproduce_run import reproduced  # noqa: F401  (fixture)

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not os.path.exists(CHROMIUM),
        reason=f"{CHROMIUM} is missing (Debian package 'chromium'; `make install-test` installs it as root)",
    ),
]


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory):
    return tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


class Visit:
    """One page of the report at one viewport width, with what it logged and requested."""

    def __init__(self, browser, report, width: int):
        self.url = report.resolve().as_uri()
        self.context = browser.new_context(viewport={"width": width, "height": 900}, offline=True)
        self.page = self.context.new_page()
        self.console, self.errors, self.requests, self.failed = [], [], [], []
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("requestfailed", lambda r: self.failed.append(r.url))
        self.page.goto(self.url, wait_until="load")
        self.page.wait_for_selector("#player.ready", timeout=10000)

    def js(self, code, *args):
        return self.page.evaluate(code, *args)


@pytest.fixture(scope="module")
def desktop(browser, reproduced):
    v = Visit(browser, reproduced.output / "report.html", 1280)
    yield v
    v.context.close()


@pytest.fixture(scope="module")
def phone(browser, reproduced):
    v = Visit(browser, reproduced.output / "report.html", 390)
    yield v
    v.context.close()


ROBOT = "document.getElementById('pl-robot')"


def _state(v):
    return v.js(
        f"(() => {{ const r = {ROBOT}; return {{frame: +r.dataset.frame, t: +r.dataset.t,"
        " plan: r.dataset.plan,"
        " singular: r.dataset.singular, cls: r.getAttribute('class') || '',"
        " align: getComputedStyle(document.getElementById('pl-align')).display,"
        " badge: r.querySelector('.pl-badge').textContent, cursor: +document.getElementById('pl-cursor')"
        ".getAttribute('x1'), readout: document.getElementById('pl-state').textContent}; })()"
    )


def _points(v):
    """C, B3 (the platform line) and A3 (its joint) as drawn, in SVG coordinates."""
    return v.js(
        f"(() => {{ const r = {ROBOT}, p = document.getElementById('pl-platform');"
        " const a3 = r.querySelector('circle[data-point=A3]'), c = r.querySelector('circle[data-point=C]');"
        " const f = (e, a) => +e.getAttribute(a);"
        " return {C: [f(p, 'x1'), f(p, 'y1')], B3: [f(p, 'x2'), f(p, 'y2')], A3: [f(a3, 'cx'), f(a3, 'cy')],"
        " Cj: [f(c, 'cx'), f(c, 'cy')]}; })()"
    )


def _choose(v, key):
    v.page.check(f"input[name=pl-plan][value={key}]")
    assert _state(v)["plan"] == key


def _data(v):
    return v.js("JSON.parse(document.getElementById('pl-data').textContent)")


# --------------------------------------------------------------------------------------------
# the page
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["desktop", "phone"])
def test_no_console_errors_and_no_network_requests(request, which):
    v = request.getfixturevalue(which)
    v.page.wait_for_timeout(200)
    bad = [(t, m) for t, m in v.console if t in ("error", "warning")]
    assert bad == [] and v.errors == []  # a CSP refusal of the inline script would be an error here
    others = [u for u in v.requests if u != v.url and not u.startswith("data:")]
    assert others == [] and v.failed == [] and v.requests[0] == v.url


def test_every_figure_is_laid_out(desktop, reproduced):
    import json

    summary = json.loads((reproduced.output / "summary.json").read_text())
    boxes = desktop.js(
        "Array.from(document.querySelectorAll('svg[id^=svg-]')).map(s => {"
        " const b = s.getBoundingClientRect(); return [s.id, b.width, b.height]; })"
    )
    assert {b[0][4:] for b in boxes} == set(summary["figures"])
    for name, w, h in boxes:
        assert w > 250 and h > 100, (name, w, h)
    assert desktop.js("document.querySelectorAll('img').length") == 0
    assert "Case 2" in desktop.page.inner_text("#verdict") and "reproduced" in desktop.page.title()


# --------------------------------------------------------------------------------------------
# the player
# --------------------------------------------------------------------------------------------
def test_play_advances_the_frame_and_pause_stops_it(desktop):
    v = desktop
    _choose(v, "case2")
    v.page.fill("#pl-slider", "0")
    s0 = _state(v)
    assert s0["frame"] == 0 and v.page.inner_text("#pl-play").endswith("play")
    v.page.click("#pl-play")
    v.page.wait_for_timeout(900)
    s1 = _state(v)
    assert s1["frame"] > 0 and s1["t"] > 0 and s1["cursor"] > s0["cursor"]  # the plots' cursor moves in step
    assert (
        "pause" in v.page.inner_text("#pl-play")
        and v.page.get_attribute("#pl-play", "aria-pressed") == "true"
    )
    v.page.click("#pl-play")
    a = _state(v)["frame"]
    v.page.wait_for_timeout(400)
    assert _state(v)["frame"] == a and v.page.get_attribute("#pl-play", "aria-pressed") == "false"


@pytest.mark.parametrize("key", ["case1", "case2", "optimal"])
def test_slider_at_a_singular_instant_shows_the_singular_configuration(desktop, key):
    v = desktop
    _choose(v, key)
    plan = next(p for p in _data(v)["plans"] if p["key"] == key)
    assert len(plan["sing"]) == 2
    v.page.fill("#pl-slider", "0")
    s = _state(v)
    assert s["singular"] == "0" and s["align"] == "none" and "singular" not in s["cls"].split()
    for k, f in enumerate(plan["sing"]):
        v.page.fill("#pl-slider", str(f))
        s = _state(v)
        assert s["frame"] == f and abs(s["t"] - plan["ts"][k]) < 1e-4
        assert s["singular"] == "1" and "singular" in s["cls"].split() and s["align"] != "none"
        assert (
            "aligned" in s["badge"]
            and f"φs{k + 1}" in s["badge"]
            and "Singular configuration" in s["readout"]
        )
        p = _points(v)  # what is drawn: A3, C and B3 on one line
        (cx, cy), (bx, by), (ax, ay) = p["C"], p["B3"], p["A3"]
        assert p["Cj"] == pytest.approx(p["C"], abs=0.11)
        ex, ey, ux, uy = bx - cx, by - cy, bx - ax, by - ay
        sine = (ex * uy - ey * ux) / ((ex * ex + ey * ey) ** 0.5 * (ux * ux + uy * uy) ** 0.5)
        assert abs(sine) < 0.01, sine
    v.page.fill("#pl-slider", str(plan["sing"][0] + 12))
    s = _state(v)
    assert s["singular"] == "0" and s["align"] == "none"
    if key == "case1":  # its torques are infinite at the singular instants: said so, not drawn as a number
        v.page.fill("#pl-slider", str(plan["sing"][0]))
        assert "∞" in _state(v)["readout"]


def test_plans_are_selectable_and_differ(desktop):
    v = desktop
    seen = {}
    for key in ("case1", "case2", "optimal"):
        _choose(v, key)
        plan = next(p for p in _data(v)["plans"] if p["key"] == key)
        v.page.fill("#pl-slider", str(plan["sing"][0]))
        seen[key] = (_state(v)["t"], v.js("document.querySelector('#pl-plots .pl-curve').getAttribute('d')"))
    assert len({t for t, _ in seen.values()}) == 3 and len({d for _, d in seen.values()}) == 3


def test_clicking_the_plot_scrubs(desktop):
    v = desktop
    _choose(v, "case2")
    v.page.locator("#pl-plots").scroll_into_view_if_needed()
    box = v.page.locator("#pl-plots").bounding_box()
    v.page.mouse.click(box["x"] + 0.75 * box["width"], box["y"] + 0.3 * box["height"])
    t1 = _state(v)["t"]
    v.page.mouse.click(box["x"] + 0.3 * box["width"], box["y"] + 0.3 * box["height"])
    t0 = _state(v)["t"]
    assert 0 < t0 < t1 < 1.5


# --------------------------------------------------------------------------------------------
# phone layout, full-size figures, screenshots
# --------------------------------------------------------------------------------------------
def test_phone_has_no_horizontal_overflow(phone):
    v = phone
    widths = v.js("[document.documentElement.scrollWidth, document.body.scrollWidth, window.innerWidth]")
    assert widths[0] <= 390 and widths[1] <= 390 and widths[2] == 390, widths
    outside = v.js(
        "Array.from(document.querySelectorAll('body *')).filter(e => !e.closest('.scroll')"
        " && !e.closest('svg') && e.getBoundingClientRect().right > 390.5).map(e => e.tagName + '#' + e.id"
        " + '.' + e.className)"
    )
    assert outside == []
    boxes = v.js(
        "Array.from(document.querySelectorAll('.scroll')).map(e => [e.clientWidth, e.scrollWidth,"
        " getComputedStyle(e).overflowX])"
    )
    assert boxes and all(cw <= 390 and ov == "auto" for cw, _, ov in boxes)
    assert any(sw > cw for cw, sw, _ in boxes)  # the wide tables scroll inside their own box
    player = v.page.locator("#player").bounding_box()
    assert player["width"] <= 390


def test_figures_open_full_size_and_close(phone):
    v = phone
    small = v.page.locator("#svg-fig2a").bounding_box()["width"]
    v.page.click("#fig-fig2a a.full")
    v.page.wait_for_timeout(100)
    assert v.js("location.hash") == "#fig-fig2a"
    assert v.js("getComputedStyle(document.getElementById('fig-fig2a')).position") == "fixed"
    full = v.page.locator("#svg-fig2a").bounding_box()["width"]
    assert full > 1.5 * small and full > 390  # its own size, scrolled inside the overlay
    assert v.js("document.documentElement.scrollWidth") <= 390
    v.page.click("#fig-fig2a a.close")
    v.page.wait_for_timeout(100)
    assert v.js("getComputedStyle(document.getElementById('fig-fig2a')).position") == "static"


def test_screenshots(desktop, phone, screenshots):
    from PIL import Image

    shots = {}
    for name, v, width in (("1280", desktop, 1280), ("390", phone, 390)):
        _choose(v, "case2")
        plan = next(p for p in _data(v)["plans"] if p["key"] == "case2")
        v.page.fill("#pl-slider", str(plan["sing"][0]))  # the player at the first singular configuration
        v.page.locator("#player").screenshot(path=str(screenshots / f"player-{name}.png"))
        v.js("history.replaceState(null, '', location.pathname); window.scrollTo(0, 0)")
        top = screenshots / f"report-{name}.png"
        v.page.screenshot(path=str(top))
        full = screenshots / f"report-{name}-full.png"
        v.page.screenshot(path=str(full), full_page=True)
        shots[name] = (top, full)
        im = Image.open(top)
        assert im.size == (width, 900)
        assert len(im.convert("RGB").getcolors(maxcolors=1 << 20) or []) > 50  # not a blank page
        assert Image.open(full).size[0] == width and Image.open(full).size[1] > 5000
    print("screenshots:", screenshots)
