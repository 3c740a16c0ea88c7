"""The code stays as docs/ARCHITECTURE.md says: small modules and functions where the run lives.

``pipeline/``, ``tracking/`` and ``cli/``: no module over 600 lines, no function over 80 lines
(the architecture issue's limits; the simulator's renderer is exempt).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "seawatch"
PACKAGES = ("pipeline", "tracking", "cli")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80


def _modules():
    for package in PACKAGES:
        yield from sorted((SRC / package).rglob("*.py"))


def _long_functions(text: str) -> list[str]:
    """Functions of ``text`` over the limit, decorators included, as ``name (n lines)``."""
    long = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            if node.end_lineno - start + 1 > MAX_FUNCTION_LINES:
                long.append(f"{node.name} ({node.end_lineno - start + 1} lines)")
    return long


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(SRC)))
def test_module_and_function_sizes(path):
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= MAX_MODULE_LINES, f"{path.name}: {text.count(chr(10))} lines"
    long = _long_functions(text)
    assert not long, f"{path.name}: {', '.join(long)}"


def test_the_limits_check_can_fail():
    """The checker above finds an 81-line method (decorator counted) and passes an 80-line one."""
    body = "\n".join(f"        x{i} = {i}" for i in range(78))
    text = f"class A:\n    @staticmethod\n    def f():\n{body}\n        return 0\n"
    assert _long_functions(text) == ["f (81 lines)"]
    shorter = text.replace("    @staticmethod\n", "")
    assert _long_functions(shorter) == []
