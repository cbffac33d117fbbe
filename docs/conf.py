"""Sphinx configuration of sphverify's documentation site.

Build (the ``docs`` extra brings Sphinx, MyST and the Furo theme)::

    pip install ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

Warnings are errors, so a broken internal link or a docstring Sphinx cannot read fails
the build. The table of the verdicts' bands is generated here from the problem registry
at every build (``explanation/_bands.md``), so it cannot drift from the code.
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

project = "sphverify"
author = "the sphverify developers"
copyright = "2026, the sphverify developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax",
              "matplotlib.sphinxext.plot_directive"]  # plots executed at every build
plot_include_source = True
plot_html_show_source_link = False
plot_formats = [("png", 100)]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "**/_*.md"]
html_theme = "furo"
html_title = "sphverify"
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True  # attributes as fields of their class, not objects of their own
# an unqualified name in a docstring's types (rho, u, dim) matching several attributes is
# ambiguous, not broken: those are not reported; a broken link still fails the build
suppress_warnings = ["myst.header", "ref.python"]


from verification.studies.report import problem_table  # noqa: E402

(Path(__file__).parent / "explanation" / "_bands.md").write_text(problem_table())
