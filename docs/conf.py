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


def _bands() -> str:
    """Markdown: every registered problem with its band (or why it has none) and source."""
    from verification import problems

    cell = lambda s: str(s).replace("|", "\\|")
    lines = ["| problem | what it tests | band of the order | quantities | source | what the literature expects |",
             "|---|---|---|---|---|---|"]
    findings = []
    for name in problems.names():
        p = problems.get(name)
        if p.band is None:
            band, qs, src = "none", "-", p.unjudged
        else:
            band, qs, src = f"[{p.band.lo:g}, {p.band.hi:g}]", ", ".join(p.band.quantities), p.band.source
        lines.append(f"| `{name}` | {cell(p.title)} | {band} | {qs} | {cell(src)} | {cell(p.literature)} |")
        findings += [f"* `{name}` / `{label}`: {text}" for label, text in sorted(p.findings.items())]
    lines += ["", "## Findings", "", "The measured reason printed under each row that fails by design (the method, "
              "not the band, would have to change), from `verification/problems/findings.py`:", ""] + findings
    return "\n".join(lines) + "\n"


(Path(__file__).parent / "explanation" / "_bands.md").write_text(_bands())
