"""Sphinx configuration for tbc."""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "osmesa")
sys.path.insert(0, os.path.abspath(".."))

import tbc  # noqa: E402

project = "tbc"
author = "The tbc developers"
copyright = "2026, the tbc developers"
release = tbc.__version__
version = tbc.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.intersphinx",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
myst_heading_anchors = 0
autosummary_generate = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
intersphinx_mapping = {}
nitpicky = False
suppress_warnings = ["ref.python"]
html_theme = "furo"
html_title = f"tbc {release}"
templates_path = []
exclude_patterns = ["_build"]
autodoc_inherit_docstrings = False
