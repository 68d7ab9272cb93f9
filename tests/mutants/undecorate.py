"""Strip the ``@_njit`` decorators from a copy of core/compiled.py, so that mutmut mutates its kernels.

mutmut 3 does not mutate decorated functions, and the trampolines it puts in their place cannot be compiled
by Numba. Run with ``NUMBA_DISABLE_JIT=1``, ``numba.njit(...)(fn)`` returns ``fn`` itself, so a kernel
without its decorator behaves exactly as the decorated one does there (nothing in the package reads a
dispatcher's attributes). ``make mutants MUTANTS_MODULE=compiled`` calls this on the mutants copy only,
never on the work tree::

    python tests/mutants/undecorate.py MUTANTS_DIR/elmap_cvx/core/compiled.py

Only decorators that are ``_njit`` or a call of it, on top-level functions, are removed; the script
refuses a file inside a git work tree's ``elmap_cvx`` that is tracked (the checkout) and checks that the
result parses and has no ``_njit`` decorator left.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path


def _is_njit(node: ast.expr) -> bool:
    """whether a decorator expression is ``_njit`` or ``_njit(...)``."""
    target = node.func if isinstance(node, ast.Call) else node
    return isinstance(target, ast.Name) and target.id == "_njit"


def njit_lines(source: str) -> list[tuple[int, int]]:
    """(first, last) 1-based line ranges of the ``_njit`` decorators of top-level functions."""
    ranges = []
    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef):
            for dec in node.decorator_list:
                if _is_njit(dec):
                    end = dec.end_lineno if dec.end_lineno is not None else dec.lineno
                    ranges.append((dec.lineno, end))
    return ranges


def undecorate(source: str) -> tuple[str, int]:
    """source without its ``_njit`` decorator lines, and how many decorators were removed."""
    lines = source.splitlines(keepends=True)
    ranges = njit_lines(source)
    drop = {i for first, last in ranges for i in range(first - 1, last)}
    for first, last in ranges:
        for i in range(first - 1, last):
            text = lines[i].split("#", 1)[0].strip()
            if i == first - 1 and not text.startswith("@"):
                raise ValueError(f"line {i + 1}: a decorator that does not start its line: {lines[i]!r}")
    out = "".join(line for i, line in enumerate(lines) if i not in drop)
    if njit_lines(out):
        raise ValueError("a _njit decorator is left")
    return out, len(ranges)


def _tracked(path: Path) -> bool:
    """whether path is a file tracked by the git work tree it lies in (then it must not be rewritten)."""
    result = subprocess.run(
        ["git", "ls-files", "--error-unmatch", path.name],
        cwd=path.parent,
        capture_output=True,
        check=False,
    )
    return result.returncode == 0


def main(argv: list[str]) -> int:
    """Rewrite each file named in argv in place; print how many decorators were removed."""
    if not argv:
        print(__doc__)
        return 2
    for name in argv:
        path = Path(name).resolve()
        if _tracked(path):
            print(f"undecorate: refusing {path}: it is tracked by a git work tree (use a mutants copy)")
            return 1
        out, n = undecorate(path.read_text())
        if n == 0:
            print(f"undecorate: no _njit decorator in {path}")
            return 1
        path.write_text(out)
        print(f"undecorate: removed {n} _njit decorators from {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
