"""Sphinx configuration of the ballbotnav documentation (built in CI with warnings as errors:
``python -m sphinx -W --keep-going -b html docs OUT``)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballbotnav import __version__  # noqa: E402

project = "ballbotnav"
author = "the ballbotnav authors"
copyright = "the ballbotnav authors"
release = __version__
version = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc"]
# The pages are Markdown; .rst is for the autosummary that numpydoc loads.
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]

# Anchors on headings down to ###, so that `page.md#section` links resolve.
myst_heading_anchors = 3

# The docstrings are numpydoc-style; render them, do not validate them, and leave the
# members of a class to autodoc (no autosummary tables).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_member_order = "bysource"

html_theme = "alabaster"
html_title = f"ballbotnav {release}"
