"""The documentation site (docs/, mkdocs.yml): every Python code block runs as written, every page is in
the navigation, and the API reference covers every module of the package.

The site itself is built by ``make docs`` (``mkdocs build --strict``), which ``.ci/run`` runs after the tests.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md"))


def blocks(page: str) -> list[tuple[int, str]]:
    """(line number, code) of each ```python block of docs/``page``."""
    text = (DOCS / page).read_text()
    return [
        (text[: m.start()].count("\n") + 1, m.group(1))
        for m in re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M)
    ]


CASES = [(page, line, code) for page in PAGES for line, code in blocks(page)]


def test_the_docs_have_python_examples() -> None:
    assert len(CASES) >= 6
    for page in ("getting-started.md", "concepts.md", "constraints.md", "robot.md", "tasks.md"):
        assert any(p == page for p, _, _ in CASES), f"docs/{page} has no Python example"


@pytest.mark.parametrize("page, line, code", CASES, ids=[f"{p}:{n}" for p, n, _ in CASES])
def test_code_block_runs(
    page: str,
    line: int,
    code: str,
    request: pytest.FixtureRequest,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if "shared/data" in code or ".toml" in code:
        request.getfixturevalue("shared_data")  # fails in CI when ../shared/data is missing
    monkeypatch.chdir(ROOT)  # blocks name files relative to the project root
    monkeypatch.setenv("MPLBACKEND", "Agg")
    exec(compile(code, f"docs/{page}:{line}", "exec"), {"__name__": "__docs__"})
    capsys.readouterr()


def _nav_pages() -> set[str]:
    text = (ROOT / "mkdocs.yml").read_text()
    return set(re.findall(r"([\w/\-]+\.md)\s*$", text, re.M))


def test_every_page_is_in_the_navigation() -> None:
    nav = _nav_pages()
    assert set(PAGES) == nav, (
        f"pages not in mkdocs.yml nav: {sorted(set(PAGES) - nav)}; "
        f"nav entries without a page: {sorted(nav - set(PAGES))}"
    )


def test_the_api_reference_covers_every_module() -> None:
    """Each module is named by a ``::: target`` line, or lies in a package rendered with its submodules."""
    targets, recursive = set(), set()
    for page in (DOCS / "api").glob("*.md"):
        text = page.read_text()
        for m in re.finditer(r"^::: ([\w.]+)\n((?:    .*\n)*)", text, re.M):
            targets.add(m[1])
            if "show_submodules: true" in m[2]:
                recursive.add(m[1])
    modules = []
    for path in sorted((ROOT / "elmap_cvx").rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"]
        if any(p.startswith("_") for p in parts) or parts[-1] == "__main__":
            continue
        modules.append(".".join(parts))
    missing = [m for m in modules if m not in targets and not any(m.startswith(r + ".") for r in recursive)]
    assert not missing, f"modules without an API page (add a '::: module' line under docs/api/): {missing}"


def test_docs_links_point_at_pages() -> None:
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#\s]+\.md)(?:#[^)]*)?\)", (DOCS / page).read_text()):
            assert (DOCS / page).parent.joinpath(target).resolve().is_file(), f"docs/{page}: broken link {target}"


def test_makefile_builds_the_site_strictly() -> None:
    text = (ROOT / "Makefile").read_text()
    assert re.search(r"^docs: .*\n\t.*mkdocs build --strict", text, re.M)
    assert "make docs" in (ROOT / ".ci" / "run").read_text()


def test_the_hook_renders_sphinx_roles_as_code() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_hooks", DOCS / "hooks.py")
    assert spec is not None and spec.loader is not None
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    html = (
        "see :func:<code>frechet</code> and :class:<code>~elmap_cvx.robot.model.RobotModel</code>, "
        "not <code>:func:</code> alone, nor :math: text"
    )
    assert hooks.on_page_content(html) == (
        "see <code>frechet</code> and <code>RobotModel</code>, not <code>:func:</code> alone, nor :math: text"
    )
    assert "hooks.py" in (ROOT / "mkdocs.yml").read_text()
