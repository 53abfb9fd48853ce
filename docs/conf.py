"""Sphinx configuration of the INFANTE stack's documentation (``make docs``).

Why Sphinx: the docstrings are numpy-style with reStructuredText roles (``:class:``, ``:mod:``,
``:func:``, ``:data:``) that Sphinx's autodoc and napoleon render and cross-reference as written;
the pages are Markdown through MyST (myst-parser), so they read the same on GitHub. The API
reference is generated from every module of the workspace's packages (autosummary, recursive);
``tests/test_docs.py`` builds the site with warnings as errors and checks that every public
module is in the reference.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The repository whose packages are documented (a test builds a copy of docs/ elsewhere and says where)
REPO = Path(os.environ.get("INFANTE_DOCS_REPO") or Path(__file__).resolve().parent.parent)
SRC = REPO / "ros2_ws" / "src"
PACKAGES = ("infante_core", "infante_ros", "infante_sim", "infante_control", "infante_bag", "infante_nav",
            "infante_missions")
for package in PACKAGES:  # the sources themselves (a symlink install points at them too)
    sys.path.insert(0, str(SRC / package))

project = "INFANTE AUV control stack"
author = "INFANTE stack developers"
copyright = "2026, INFANTE stack developers"  # noqa: A001 - Sphinx's name
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon",
              "sphinx.ext.mathjax", "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "results/README.md"]
root_doc = "index"
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True  # a docstring's Attributes as fields: autodoc documents the members themselves
html_theme = "alabaster"
html_theme_options = {"description": "depth and path control of the INFANTE AUV on ROS 2 Jazzy",
                      "fixed_sidebar": True}
html_title = project
# a short name in a docstring's type ("n", "x") that several classes have as attributes is left unlinked
# instead of warned about; links between the pages and to modules, classes and functions are checked
suppress_warnings = ["myst.header", "ref.python"]
