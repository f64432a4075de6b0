"""Sphinx configuration of the twinsph docs (MyST Markdown pages, furo theme).

Build (warnings are errors), from the repository root:

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The pages document the checkout they sit in: the repository root goes first on sys.path, so
`import twinsph` (and the figure scripts in docs/figures/) read this tree's code.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import twinsph  # noqa: E402

project = "twinsph"
author = "the twinsph authors"
copyright = "2026, the twinsph authors"
release = version = twinsph.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    # MathJax 3.2.2 shipped in a package: copied into _static/mathjax/, so the pages typeset
    # their equations with no network (sphinx.ext.mathjax alone loads it from a CDN)
    "sphinx-mathjax-offline",
    "sphinx.ext.doctest",
    "sphinx_design",
    "matplotlib.sphinxext.plot_directive",
    "cudaobject",
    "codelines",
    "casetable",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
# notes beside figures are not pages
exclude_patterns = ["_build", "figures/*.md", "figures/**/*.md"]

myst_enable_extensions = ["colon_fence", "dollarmath", "amsmath", "deflist"]
myst_heading_anchors = 3

# autodoc: numpy-style docstrings, signatures with their type hints in the description
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False

# the plot directive: scripts in docs/figures/, run at build time at small sizes
plot_include_source = False
plot_html_show_source_link = True
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.dpi": 110, "savefig.bbox": "tight", "font.size": 9}
plot_apply_rcparams = True

pygments_style = "sphinx"
html_theme = "furo"
html_title = f"twinsph {release}"
html_static_path = ["_static"]
html_css_files = ["twinsph.css"]
html_theme_options = {"navigation_with_keys": True}
