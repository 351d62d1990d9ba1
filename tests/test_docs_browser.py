"""The built docs in a real browser: headless Chromium over the DevTools protocol (``reproduce/_cdp.py``).

The front page, a family guide, the modelling page (MathJax), an API page and the gallery load at 400 px and
1400 px with no console error, no failed request, no request leaving the site (MathJax is served
from ``_static``), and nothing wider than the window. Screenshots of each go to a temporary
directory and, when ``AQUAROM_ARTEFACTS`` is set, to ``$AQUAROM_ARTEFACTS/docs/`` too (``.ci/run``
sets it to ``.ci-out/screenshots``); their paths are printed. Marked ``browser``: skipped without a
Chromium, and without Sphinx (the docs are built once per session by the ``built_docs`` fixture).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from reproduce._cdp import Browser, find_chromium

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.docs]

WIDTHS = (400, 1400)
PAGES = {
    "index": "index.html",
    "guide-aqua": "guides/aqua.html",
    "modelling": "modelling.html",
    "api-results": "api/aquarom.results.html",
    "gallery": "gallery/index.html",
}


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    exe = find_chromium()
    if exe is None:
        pytest.skip("no Chromium installed (Debian: apt-get install -y chromium); browser tests need one")
    b = Browser(exe, tmp_path_factory.mktemp("chromium-profile-docs"))
    try:
        yield b
    finally:
        b.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    dirs = [tmp_path_factory.mktemp("docs-screenshots")]
    if os.environ.get("AQUAROM_ARTEFACTS"):
        dirs.append(Path(os.environ["AQUAROM_ARTEFACTS"]) / "docs")

    def save(page, name: str) -> list[Path]:
        first = page.screenshot(dirs[0] / f"{name}.png", full=True, max_height=6000)
        paths = [first]
        for d in dirs[1:]:
            d.mkdir(parents=True, exist_ok=True)
            paths.append(Path(shutil.copyfile(first, d / first.name)))
        for p in paths:
            print(f"screenshot: {p}")
        return paths

    return save


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("name", list(PAGES))
def test_page_loads_cleanly_and_fits(browser, built_docs, shots, name, width):
    path = built_docs / PAGES[name]
    assert path.is_file(), path
    page = browser.new_page(width)
    try:
        page.goto(path.as_uri())
        if name == "modelling":  # MathJax typesets after load: wait for it, then check it rendered
            page.eval(
                "new Promise(r => { const t0 = Date.now(); (function w() {"
                " if ((window.MathJax && MathJax.startup && MathJax.startup.promise) || Date.now() - t0 > 10000)"
                " (window.MathJax && MathJax.startup ? MathJax.startup.promise : Promise.resolve()).then(() => r(true));"
                " else setTimeout(w, 50); })(); })"
            )
            assert page.eval("document.querySelectorAll('mjx-container').length") > 10
        page.settle()
        assert page.console_errors() == []
        assert page.failed_requests() == []
        outside = [u for u in page.requests() if not u.startswith(("file://", "data:", "about:"))]
        assert outside == [], f"requests leaving the site: {outside}"
        inner, scroll = page.eval("[window.innerWidth, document.documentElement.scrollWidth]")
        assert inner == width
        assert scroll <= inner, f"{PAGES[name]} overflows horizontally at {width} px: {scroll} > {inner}"
        assert page.eval("document.querySelector('h1') !== null")
        # every image loaded (the gallery's figures are files next to the page)
        broken = page.eval("[...document.images].filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src)")
        assert broken == []
        if name == "gallery":
            assert page.eval("document.images.length") >= 5
        shots(page, f"docs-{name}-{width}px")
    finally:
        page.close()


def test_api_page_documents_the_module(browser, built_docs):
    page = browser.new_page(1400)
    try:
        page.goto((built_docs / "api" / "aquarom.results.html").as_uri())
        page.settle()
        ids = page.eval("[...document.querySelectorAll('dt[id]')].map(e => e.id)")
        for name in ("aquarom.results.SimResult", "aquarom.results.BatchResult", "aquarom.results.Reason"):
            assert name in ids
        # the autosummary table links to each entry on the page
        broken = page.eval(
            "[...document.querySelectorAll('table.autosummary a.reference.internal')].map(a => a.getAttribute('href'))"
            ".filter(h => h.startsWith('#') && !document.getElementById(decodeURIComponent(h.slice(1))))"
        )
        assert broken == []
    finally:
        page.close()
