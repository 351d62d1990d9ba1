"""report.html in a real browser: headless Chromium over the DevTools protocol (see ``_cdp`` for why).

Run with ``-m "browser or not browser"`` (or ``-m browser``); they skip when no Chromium is
installed (Debian: ``apt-get install -y chromium``). Screenshots go to a temporary directory
and, when ``AQUAROM_ARTEFACTS`` is set, to that directory too; their paths are printed.
"""

from __future__ import annotations

import json
import os
import shutil
from collections import Counter
from pathlib import Path

import pytest

from aquarom.reproduce.report import write_report

from ._synthetic import all_claims, load_sections

pytestmark = pytest.mark.browser

WIDTHS = (400, 1400)
BASELINE = Path(os.environ.get("AQUAROM_BASELINE_RESULTS", "/work/baseline/results"))

VISIBLE = "[...document.querySelectorAll('.claim')].filter(e => e.checkVisibility()).map(e => e.id)"


@pytest.fixture(scope="module")
def report(synthetic):
    sections, errors, out = synthetic
    return write_report(out, sections, errors), sections


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory):
    dirs = [tmp_path_factory.mktemp("report-screenshots")]
    if os.environ.get("AQUAROM_ARTEFACTS"):
        dirs.append(Path(os.environ["AQUAROM_ARTEFACTS"]))

    def save(page, name: str, *, full: bool = True) -> list[Path]:
        first = page.screenshot(dirs[0] / f"{name}.png", full=full)
        paths = [first]
        for d in dirs[1:]:
            d.mkdir(parents=True, exist_ok=True)
            paths.append(Path(shutil.copyfile(first, d / first.name)))
        for p in paths:
            print(f"screenshot: {p}")
        return paths

    return save


def _open(browser, path: Path, width: int):
    page = browser.new_page(width)
    page.goto(path.as_uri().replace("%23", "#"))
    page.settle()
    return page


def _check_clean(page, path: Path) -> None:
    assert page.console_errors() == []
    assert page.failed_requests() == []
    # nothing but the page itself (embedded data: URIs are no request to anything)
    others = [u for u in page.requests() if u != path.as_uri() and not u.startswith("data:")]
    assert others == []


@pytest.mark.parametrize("width", WIDTHS)
def test_loads_cleanly_and_fits_the_width(browser, report, artefacts, width):
    path, sections = report
    page = _open(browser, path, width)
    try:
        _check_clean(page, path)
        inner, scroll = page.eval("[window.innerWidth, document.documentElement.scrollWidth]")
        assert inner == width  # the viewport meta: a phone does not lay the page out at 980 px
        assert scroll <= inner, f"page overflows horizontally at {width} px: {scroll} > {inner}"
        # the explanation of a claim gets a readable width (the old table gave it 124 px)
        widths = page.eval("[...document.querySelectorAll('.explanation')].map(e => e.getBoundingClientRect().width)")
        assert widths and min(widths) >= min(0.75 * width, 700)
        if width < 800:  # cards: no 7-column rows on a phone
            assert page.eval("getComputedStyle(document.querySelector('table.claims tbody')).display") == "block"
        artefacts(page, f"report-synthetic-{width}px")
    finally:
        page.close()


def test_every_claim_id_and_section_key_is_an_element(browser, report):
    path, sections = report
    page = _open(browser, path, 1400)
    try:
        ids = [c.id for c in all_claims(sections)] + [s.key for s in sections]
        found = page.eval(
            f"{json.dumps(ids)}.map(i => {{const e = document.getElementById(i);"
            "return !!e && e === document.querySelector('#' + CSS.escape(i));})"
        )
        assert all(found), [i for i, ok in zip(ids, found, strict=True) if not ok]
    finally:
        page.close()
    # a link to report.html#<claim id> from elsewhere lands on the claim
    page = _open(browser, Path(path.as_posix() + "#aqua.table1.pitch"), 1400)
    try:
        top = page.eval("document.getElementById('aqua.table1.pitch').getBoundingClientRect().top")
        assert 0 <= top < 200
        # and nothing (a sticky bar) covers it
        assert page.eval(
            "(e => {const r = e.getBoundingClientRect();"
            "return document.elementFromPoint(r.left + 20, r.top + 8).closest('.claim') === e;})"
            "(document.getElementById('aqua.table1.pitch'))"
        )
        assert page.eval("document.querySelector(':target').id") == "aqua.table1.pitch"
    finally:
        page.close()


def test_contents_links_resolve(browser, report):
    path, sections = report
    page = _open(browser, path, 1400)
    try:
        broken = page.eval(
            "[...document.querySelectorAll('#contents a, #summary a')].map(a => a.getAttribute('href'))"
            ".filter(h => !h.startsWith('#') || !document.getElementById(decodeURIComponent(h.slice(1))))"
        )
        assert broken == []
        key = sections[1].key
        page.click(f"#contents a[href='#{key}']")
        assert page.eval("decodeURIComponent(location.hash)") == f"#{key}"
        top = page.eval(f"document.getElementById({json.dumps(key)}).getBoundingClientRect().top")
        assert 0 <= top < 200
    finally:
        page.close()


def test_status_and_paper_filters_hide_and_show_claims(browser, report, artefacts):
    path, sections = report
    claims = all_claims(sections)
    counts = Counter(c.status for c in claims)
    page = _open(browser, path, 1400)
    try:
        assert page.eval("document.getElementById('filters').checkVisibility()")
        assert len(page.eval(VISIBLE)) == len(claims)
        page.click("#filters input[value='differs']")  # untick differs
        shown = page.eval(VISIBLE)
        assert len(shown) == len(claims) - counts["differs"]
        assert not {c.id for c in claims if c.status == "differs"} & set(shown)
        assert f"Showing {len(shown)} of {len(claims)}" in page.eval(
            "document.getElementById('filter-count').textContent"
        )
        page.click("#filters button[data-only='differs']")
        shown = page.eval(VISIBLE)
        assert sorted(shown) == sorted(c.id for c in claims if c.status == "differs")
        artefacts(page, "report-synthetic-only-differs-1400px", full=False)
        page.click("#filters input[value='differs']")  # now nothing is ticked
        assert page.eval(VISIBLE) == []
        # each section whose claims are all hidden says so
        assert page.eval("[...document.querySelectorAll('section.paper .none-match')].every(e => e.checkVisibility())")
        page.click("#filter-reset")
        assert len(page.eval(VISIBLE)) == len(claims)
        paper = sections[1].paper
        page.eval(
            f"(s => {{s.value = {json.dumps(paper)}; s.dispatchEvent(new Event('change', {{bubbles: true}}));}})"
            "(document.getElementById('paper-filter'))"
        )
        assert sorted(page.eval(VISIBLE)) == sorted(c.id for s in sections if s.paper == paper for c in s.claims)
        # following a link to a claim the filter hides shows everything again
        page.eval("location.hash = '#aqua.table1.pitch'")
        page.settle()
        assert len(page.eval(VISIBLE)) == len(claims)
    finally:
        page.close()


def test_without_javascript_everything_shows(browser, report):
    path, sections = report
    page = browser.new_page(400)
    try:
        page.call("Emulation.setScriptExecutionDisabled", value=True)
        page.goto(path.as_uri())  # DevTools' own evaluate still runs with page scripts disabled
        visible = page.eval(VISIBLE)
        assert len(visible) == len(all_claims(sections))
        assert page.eval("document.getElementById('filters').checkVisibility()") is False
    finally:
        page.close()


@pytest.mark.parametrize("width", WIDTHS)
def test_figure_opens_full_size(browser, report, artefacts, width):
    path, sections = report
    page = _open(browser, path, width)
    try:
        fid = page.eval("document.querySelector('figure.fig').id")
        img = f"document.getElementById({json.dumps(fid)}).querySelector('img')"
        natural, shown = page.eval(f"[{img}.naturalWidth, {img}.getBoundingClientRect().width]")
        column = page.eval("document.querySelector('section.paper').getBoundingClientRect().width")
        assert shown >= min(natural, column) - 2  # full column width, or its own size if smaller
        page.click(f"#{fid} a.zoom")
        assert page.eval("decodeURIComponent(location.hash)") == f"#{fid}"
        assert page.eval(f"Math.round({img}.getBoundingClientRect().width)") == natural
        assert page.eval(f"getComputedStyle({img}.parentElement).position") == "fixed"
        artefacts(page, f"report-synthetic-figure-open-{width}px", full=False)
        page.press("Escape", 27)
        assert page.eval(f"getComputedStyle({img}.parentElement).position") != "fixed"
        page.click(f"#{fid} a.zoom")
        page.click(f"#{fid} a.close")
        assert page.eval(f"getComputedStyle({img}.parentElement).position") != "fixed"
    finally:
        page.close()


def test_print_hides_the_controls(browser, report):
    path, _ = report
    page = _open(browser, path, 1400)
    try:
        page.call("Emulation.setEmulatedMedia", media="print")
        page.settle()
        assert page.eval("document.getElementById('contents').checkVisibility()") is False
        assert page.eval("document.getElementById('filters').checkVisibility()") is False
    finally:
        page.close()


@pytest.mark.skipif(not (BASELINE / "results.json").exists(), reason=f"no finished run at {BASELINE}")
def test_baseline_run_smoke(browser, tmp_path, artefacts):
    """A real run's content (83 claims, 20 figures): size, overflow, height before and after."""
    sections = load_sections(BASELINE)
    path = write_report(tmp_path, sections, [])
    old = BASELINE / "report.html"
    size, old_size = path.stat().st_size, old.stat().st_size if old.exists() else None
    print(f"report.html: {size / 2**20:.2f} MiB (the run's own: {old_size and old_size / 2**20:.2f} MiB)")
    if old_size:
        assert size < 1.3 * old_size  # figures are embedded once
    for width in WIDTHS:
        page = _open(browser, path, width)
        try:
            _check_clean(page, path)
            h, scroll, inner = page.eval(
                "[document.documentElement.scrollHeight, document.documentElement.scrollWidth, innerWidth]"
            )
            assert scroll <= inner
            assert page.eval("document.querySelectorAll('.claim').length") == sum(len(s.claims) for s in sections)
            artefacts(page, f"report-baseline-{width}px", full=False)
        finally:
            page.close()
        before = None
        if old.exists():
            page = _open(browser, old, width)
            before = page.eval("document.documentElement.scrollHeight")
            page.close()
        print(f"page height at {width} px: {before} px (the run's own report.html) -> {h} px")


@pytest.mark.parametrize("width", WIDTHS)
def test_status_badges_stay_inside_their_cells(browser, report, width):
    path, _ = report
    page = _open(browser, path, width)
    try:
        out = page.eval(
            "[...document.querySelectorAll('td.status .badge')].filter(b => {"
            "const r = b.getBoundingClientRect(), c = b.closest('td').getBoundingClientRect();"
            "return r.right > c.right + 0.5 || r.left < c.left - 0.5;}).map(b => b.textContent)"
        )
        assert out == []
    finally:
        page.close()
