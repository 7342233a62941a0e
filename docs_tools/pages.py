"""The project's documentation as text: the README (the front door) and the pages of the
documentation site (``docs/``, built by MkDocs). The benchmark's generated tables and the tests that
run what the documentation prints read it through here, wherever a section lives.

The Findings pages' generated tables (``docs/findings/<study>/``, written by the studies' commands)
are not pages a person writes and are left out.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"


def pages() -> list[Path]:
    """The README, then every written page of the site in path order."""
    written = [p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0] == "findings"
               or len(p.relative_to(DOCS).parts) == 2]
    return [README, *sorted(written)]


def section(title: str) -> str:
    """The text under the heading ``title`` (any level, on any page) up to the next heading of
    the same or a higher level (a ``#`` line inside a fenced code block is no heading); a
    ``KeyError`` naming the title when no page has it."""
    for page in pages():
        lines = page.read_text().split("\n")
        level, start, fenced = None, None, False
        for i, line in enumerate(lines):
            if line.startswith("```"):
                fenced = not fenced
            heading = None if fenced else re.match(r"^(#+) (.*)$", line)
            if heading and start is None and heading.group(2) == title:
                level, start = len(heading.group(1)), i + 1
            elif heading and start is not None and len(heading.group(1)) <= level:
                return "\n".join(lines[start:i]) + "\n"
        if start is not None:
            return "\n".join(lines[start:])
    raise KeyError(f"no page has a section {title!r}")


def code_blocks(language: str, text: str | None = None) -> list[str]:
    """The fenced ``language`` blocks of ``text`` (default: every page's, in order)."""
    texts = [text] if text is not None else [p.read_text() for p in pages()]
    return [block for t in texts for block in re.findall(rf"```{language}\n(.*?)```", t, re.S)]
