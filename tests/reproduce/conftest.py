"""Fixtures of the report tests: a small synthetic run, and a headless Chromium (see ``_cdp``)."""

from __future__ import annotations

import pytest


def pytest_configure(config):
    # Registered here so that `--strict-markers` accepts it; pyproject.toml should list it too.
    config.addinivalue_line("markers", "browser: drives a headless Chromium (skipped when none is installed)")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """``(sections, errors, out_dir)`` of a small synthetic run with every status."""
    from ._synthetic import synthetic_sections

    out = tmp_path_factory.mktemp("synthetic")
    sections, errors = synthetic_sections(out)
    return sections, errors, out


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium driven over the DevTools protocol; skips if no Chromium is installed."""
    from ._cdp import Browser, find_chromium

    exe = find_chromium()
    if exe is None:
        pytest.skip("no Chromium installed (Debian: apt-get install -y chromium); browser tests need one")
    b = Browser(exe, tmp_path_factory.mktemp("chromium-profile"))
    try:
        yield b
    finally:
        b.close()
