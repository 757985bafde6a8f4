"""Lines, lines of code and modules per package of ``src/strawpush`` (issue 21's measure).

    python experiments/code_size.py [SRC]

A line of code is a line that is not blank, not only a comment and not inside a docstring.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path


def _docstring_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            v = body[0].value
            if isinstance(v, ast.Constant) and isinstance(v.value, str):
                lines.update(range(body[0].lineno, (body[0].end_lineno or body[0].lineno) + 1))
    return lines


def measure(path: Path) -> tuple[int, int]:
    text = path.read_text()
    doc = _docstring_lines(ast.parse(text))
    code = sum(
        1
        for i, line in enumerate(text.splitlines(), 1)
        if line.strip() and not line.strip().startswith("#") and i not in doc
    )
    return len(text.splitlines()), code


def main(src: Path) -> None:
    rows: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
    for p in sorted(src.rglob("*.py")):
        rel = p.relative_to(src).parts
        pkg = rel[0] if len(rel) > 1 else "(top)"
        n, c = measure(p)
        r = rows[pkg]
        r[0] += 1
        r[1] += n
        r[2] += c
    print(f"{'package':10} {'modules':>7} {'lines':>7} {'code':>7}")
    for pkg, (m, n, c) in sorted(rows.items(), key=lambda kv: -kv[1][1]):
        print(f"{pkg:10} {m:7d} {n:7d} {c:7d}")
    tot = [sum(r[i] for r in rows.values()) for i in range(3)]
    print(f"{'total':10} {tot[0]:7d} {tot[1]:7d} {tot[2]:7d}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "src/strawpush")
