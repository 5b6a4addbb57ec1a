"""Sphinx configuration of the beamgyro documentation (issue 16: the site skeleton).

Build: ``python -m pip install -e ".[docs]" && sphinx-build -W -b html docs docs/_build/html``.
The Markdown notes of this folder are pages (myst-parser); the API reference is generated
from the docstrings (autodoc + numpydoc); the CLI reference from the typer app
(``_ext/cli_reference.py``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

import beamgyro  # noqa: E402

project = "beamgyro"
author = "the beamgyro developers"
release = beamgyro.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "cli_reference",
    "sphinx_gallery.gen_gallery",
    "matplotlib.sphinxext.plot_directive",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**/__pycache__", "*.json"]
autosummary_generate = True
templates_path = ["_templates"]  # autosummary/module.rst: a page per public name and module
autosummary_ignore_module_all = False  # the API reference is what each module exports
autodoc_typehints = "none"  # numpydoc shows the types from the docstrings
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()  # validation runs in the tests (issue 16 item 4)
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing"]  # links to source files outside the site

html_theme = "pydata_sphinx_theme"
html_title = f"beamgyro {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}

# The example gallery (``examples/``): executed at a normal build; the tests build the site with
# ``-D plot_gallery=0`` (rendered, not run) and run every script once in its fast mode
# (tests/test_gallery.py, ``BEAMGYRO_GALLERY_FAST=1``).
os.environ.setdefault("MPLBACKEND", "Agg")
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"(__init__|_fast)\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}
plot_html_show_source_link = False
plot_formats = [("png", 110)]
