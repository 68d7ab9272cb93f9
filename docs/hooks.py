"""mkdocs hook: the docstrings use Sphinx roles (``:func:`name```); render them as plain code.

mkdocstrings renders docstrings as Markdown, where ``:func:`frechet``` would show the role text. After
each page is rendered, ``:role:<code>target</code>`` becomes ``<code>target</code>`` (for ``~a.b.c``
targets, ``<code>c</code>``, as Sphinx shows them).
"""

from __future__ import annotations

import re

_ROLES = "func|class|meth|data|mod|attr|exc|obj|const|ref|term|math"
_ROLE = re.compile(rf":(?:py:)?(?:{_ROLES}):(<code[^>]*>)(~?)([^<]*)</code>")


def _replace(m: re.Match[str]) -> str:
    target = m.group(3)
    if m.group(2):  # ~a.b.c -> c
        target = target.rsplit(".", 1)[-1]
    return f"{m.group(1)}{target}</code>"


def on_page_content(html: str, **kwargs: object) -> str:
    """Strip Sphinx roles in front of inline code in the rendered HTML of every page."""
    return _ROLE.sub(_replace, html)
