"""Sphinx configuration of the aquarom docs: ``sphinx-build -W --keep-going -b html docs docs/_build/html``.

Markdown pages through MyST; the API reference by autodoc + autosummary with napoleon (the
docstrings are numpydoc-style with Sphinx roles); math by MathJax, served from the site's
``_static`` (``sphinx-mathjax-offline``) so the pages make no request outside the site. Generated at build time
(``_ext/``): the API pages (``aquarom_api``), the example gallery (``aquarom_gallery``), and every
table that describes code (``aquarom_tables``: parameters, presets, schemas, metrics, reasons, the
reproduction results).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))  # document this checkout, not whatever aquarom is installed

import aquarom  # noqa: E402

project = "aquarom"
author = "aquarom developers"
copyright = "aquarom developers"  # noqa: A001 - Sphinx's name
release = version = aquarom.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from _static: the pages request nothing outside the site
    "aquarom_api",
    "aquarom_gallery",
    "aquarom_tables",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
autodoc_mock_imports: list[str] = []
autosummary_generate = False  # the module pages are written by aquarom_api, every entry on its module's page
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True  # Attributes sections as fields: no duplicate of the members autodoc documents
napoleon_attr_annotations = True
add_module_names = False
python_use_unqualified_type_names = True

html_theme = "furo"
html_title = f"aquarom {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
html_copy_source = False
html_last_updated_fmt = None

# An unqualified :attr:`ok` in a docstring matches every class's ``ok``; Sphinx picks the current
# class's (or the first) and warns. Those warnings say nothing about a broken link, so they are off.
suppress_warnings = ["ref.python"]
