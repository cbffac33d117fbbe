"""JUnit XML for CI systems: one ``<testcase>`` per verdict."""
from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

__all__ = ["Case", "junit_xml"]


@dataclass
class Case:
    """One verdict: ``status`` is ``"pass"``, ``"fail"`` or ``"skip"``; ``message`` says
    why it failed or was skipped, ``output`` holds the measured numbers."""

    name: str
    status: str
    message: str = ""
    output: str = ""
    time_s: float = 0.0


def junit_xml(cases: list[Case], suite_name: str) -> str:
    lines = []
    failures = skipped = 0
    for c in cases:
        body = ""
        if c.status == "fail":
            failures += 1
            body = f"<failure message={quoteattr(c.message)}/>"
        elif c.status == "skip":
            skipped += 1
            body = f"<skipped message={quoteattr(c.message)}/>"
        if c.output:
            body += f"<system-out>{escape(c.output)}</system-out>"
        lines.append(f"  <testcase classname={quoteattr(suite_name)} name={quoteattr(c.name)} "
                     f'time="{c.time_s:.3f}">{body}</testcase>')
    head = (f'<?xml version="1.0" encoding="utf-8"?>\n<testsuite name={quoteattr(suite_name)} '
            f'tests="{len(cases)}" failures="{failures}" errors="0" skipped="{skipped}">')
    return "\n".join([head] + lines + ["</testsuite>", ""])
