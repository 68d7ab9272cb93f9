"""Every Python code block of README.md and examples/README.md runs as written (from the project root)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ["README.md", "examples/README.md"]


def blocks(doc: str) -> list[tuple[int, str]]:
    """(line number, code) of each ```python block of ``doc``."""
    text = (ROOT / doc).read_text()
    out = []
    for m in re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M):
        out.append((text[: m.start()].count("\n") + 1, m.group(1)))
    return out


CASES = [(doc, line, code) for doc in DOCS for line, code in blocks(doc)]


def test_the_documents_have_python_examples():
    assert len(CASES) >= 3


@pytest.mark.parametrize("doc, line, code", CASES, ids=[f"{d}:{n}" for d, n, _ in CASES])
def test_code_block_runs(doc, line, code, tmp_path, monkeypatch, capsys, shared_data):
    monkeypatch.chdir(ROOT)  # blocks name files relative to the project root
    monkeypatch.setenv("MPLBACKEND", "Agg")
    if "out/" in code:
        monkeypatch.chdir(tmp_path)  # blocks that write outputs do so in a scratch folder
        os.symlink(ROOT / "examples", tmp_path / "examples")
    exec(compile(code, f"{doc}:{line}", "exec"), {"__name__": "__readme__"})
    capsys.readouterr()
