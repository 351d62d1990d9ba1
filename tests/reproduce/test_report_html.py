"""The report's HTML structure, without a browser (``test_report_browser`` checks what a reader sees)."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest

from aquarom.reproduce.report import OTHER_STYLE, STATUS_STYLE, render, status_label, write_report

from ._synthetic import all_claims

_VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class _Page(HTMLParser):
    """Elements with an id (tag, attributes, text inside), every start tag, the document's text."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: dict[str, list[dict]] = {}
        self.tags: list[tuple[str, dict]] = []
        self._open: list[dict] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag in _VOID:
            if "id" in a:
                self.ids.setdefault(a["id"], []).append({"tag": tag, "attrs": a, "text": ""})
            return
        el = {"tag": tag, "attrs": a, "text": ""}
        if "id" in a:
            self.ids.setdefault(a["id"], []).append(el)
        self._open.append(el)

    def handle_endtag(self, tag):
        for i in range(len(self._open) - 1, -1, -1):
            if self._open[i]["tag"] == tag:
                del self._open[i:]
                return

    def handle_data(self, data):
        for el in self._open:
            if "id" in el["attrs"]:
                el["text"] += data


@pytest.fixture(scope="module")
def page(synthetic):
    sections, errors, out = synthetic
    path = write_report(out, sections, errors, quick=True)
    text = path.read_text(encoding="utf-8")
    p = _Page()
    p.feed(text)
    return text, p, sections, errors, path


def test_head_has_viewport_lang_title_charset(page):
    text, p, *_ = page
    metas = [a for t, a in p.tags if t == "meta"]
    assert {"name": "viewport", "content": "width=device-width, initial-scale=1"} in metas
    assert any(a.get("charset", "").lower() == "utf-8" for a in metas)
    assert [a.get("lang") for t, a in p.tags if t == "html"] == ["en"]
    title = re.search(r"<title>(.*?)</title>", text, flags=re.S)
    assert title and "10 claims" in title.group(1)


def test_has_a_plain_table_tag(page):
    # .ci/check_results.py looks for the literal "<table>" in report.html
    assert "<table>" in page[0]


def test_one_element_per_claim_id_and_section_key(page):
    _, p, sections, *_ = page
    for c in all_claims(sections):
        assert len(p.ids.get(c.id, [])) == 1, c.id
        assert p.ids[c.id][0]["attrs"]["data-status"] == c.status
    for s in sections:
        assert len(p.ids.get(s.key, [])) == 1 and p.ids[s.key][0]["tag"] == "section", s.key
    dup = {i: len(v) for i, v in p.ids.items() if len(v) > 1}
    assert not dup, f"duplicate ids: {dup}"


def test_every_fragment_link_has_a_target(page):
    _, p, *_ = page
    hrefs = [a["href"] for t, a in p.tags if t == "a" and a.get("href", "").startswith("#")]
    assert hrefs
    missing = sorted({h for h in hrefs if h[1:] not in p.ids})
    assert not missing, missing


def test_no_network_references(page):
    text, p, *_ = page
    for tag, a in p.tags:
        for attr in ("src", "href", "srcset", "action", "data", "poster"):
            v = a.get(attr)
            if v is not None:
                assert v.startswith(("#", "data:image/png;base64,")), f"<{tag} {attr}={v[:80]!r}>"
        assert tag not in ("link", "iframe", "object", "embed", "base"), tag
        if tag == "script":
            assert "src" not in a
    css = " ".join(re.findall(r"<style>(.*?)</style>", text, flags=re.S))
    assert "url(" not in css and "@import" not in css
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", text, flags=re.I)


def test_status_text_and_every_claim_listed(page):
    text, p, sections, *_ = page
    for c in all_claims(sections):
        el = p.ids[c.id][0]
        assert status_label(c.status) in el["text"], c.id
        assert c.claim in el["text"]
        if c.explanation:
            assert c.explanation[:60] in el["text"]
    toc = p.ids["contents"][0]["text"]
    for c in all_claims(sections):
        assert c.id in toc, c.id
    # counts per status in the summary, unknown statuses included, as text
    summary = p.ids["summary"][0]["text"]
    for st in {c.status for c in all_claims(sections)}:
        assert status_label(st) in summary


def test_citation_paper_file_and_errors(page):
    text, p, sections, errors, _ = page
    summary = p.ids["summary"][0]["text"]
    assert "Characterization and Modeling of Rotational Responses" in summary  # aquarom.refs
    # the quadruped's record: its authors as the text spells them (no venue: the text states none)
    assert "Pérez Bayas" in summary and "Method to Develop Legs for Underwater Robots" in summary
    assert "no-such-paper.txt" in summary
    err = p.ids["errors"][0]["text"]
    assert errors[0][0] in err and "RuntimeError: boom" in err
    assert "quick mode" in text


def test_figures_embedded_with_a_full_size_link(page):
    text, p, sections, *_ = page
    n_fig = sum(len(s.figures) for s in sections)
    imgs = [a for t, a in p.tags if t == "img"]
    assert len(imgs) == n_fig
    assert all(a["src"].startswith("data:image/png;base64,") and int(a["width"]) > 0 for a in imgs)
    figs = [i for i, v in p.ids.items() if v[0]["tag"] == "figure"]
    assert len(figs) == n_fig
    for fid in figs:
        assert any(t == "a" and a.get("class") == "zoom" and a["href"] == f"#{fid}" for t, a in p.tags)


def test_text_is_escaped_and_unknown_status_rendered():
    from aquarom.claims import Section

    from ._synthetic import FakeClaim

    bad = FakeClaim(
        "x.<b>",
        "f.txt",
        "<i>w</i>",
        "<script>alert(1)</script>",
        "<v>",
        1,
        "-",
        {"why": "<u>"},
        "odd'status",
        "<img src=x onerror=alert(1)>",
    )
    text = render([Section("k'\"<", "<title>", "f.txt", [bad])], [("<p>", "<tb>")])
    assert "<script>alert(1)</script>" not in text and "<img src=x" not in text and "<b>" not in text
    assert "odd&#x27;status" in text and "st-other" in text


def test_empty_run_still_renders(tmp_path):
    path = write_report(tmp_path, [], [("p", "Traceback\nValueError: x")])
    text = path.read_text()
    assert "ValueError: x" in text and "id='errors'" in text
    assert [f.name for f in tmp_path.iterdir()] == ["report.html"]  # atomic: no temporary left


def _luminance(hex_colour: str) -> float:
    rgb = [int(hex_colour.lstrip("#")[i : i + 2], 16) / 255 for i in (0, 2, 4)]
    lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def _contrast(a: str, b: str) -> float:
    la, lb = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


@pytest.mark.parametrize("status", [*STATUS_STYLE, "other"])
def test_status_colours_have_accessible_contrast(status):
    sym, fg, bg, accent, _ = STATUS_STYLE.get(status, OTHER_STYLE)
    assert sym and _contrast(fg, bg) >= 7.0  # WCAG AAA for text
    assert _contrast(accent, "#ffffff") >= 3.0  # non-text (borders)
