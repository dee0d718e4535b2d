"""Small functions: none in the package, the schemas or the services is longer than
``MAX_LINES``, counting its statements after the docstring and not the signatures of functions
defined in it (a CLI command's option list is its signature, and does not count)."""
import ast

import pytest

from tests.conftest import REPO

MAX_LINES = 60


def _body(node) -> list:
    return node.body[1:] if ast.get_docstring(node) is not None and len(node.body) > 1 else node.body


def _signature_lines(node) -> int:
    """Lines of ``node``'s signature (decorators to the first statement after its docstring)."""
    start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
    return _body(node)[0].lineno - start


def _long_functions(path) -> list[str]:
    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, functions):
            nested = [n for n in ast.walk(node) if n is not node and isinstance(n, functions)]
            lines = node.end_lineno - _body(node)[0].lineno + 1 - sum(_signature_lines(n) for n in nested)
            if lines > MAX_LINES:
                out.append(f"{node.name} (line {node.lineno}): {lines} lines")
    return out


@pytest.mark.parametrize("path", sorted(p for d in ("pipeline", "schemas", "services")
                                        for p in (REPO / d).rglob("*.py")), ids=lambda p: str(p.relative_to(REPO)))
def test_functions_are_short(path):
    found = _long_functions(path)
    assert not found, f"{path.relative_to(REPO)}: split these into functions with one job each: {found}"


def test_the_count_sees_a_long_body_but_not_an_option_list(tmp_path):
    options = "".join(f"    o{i}: int = 0,\n" for i in range(70))
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_LINES + 1))
    path = tmp_path / "m.py"
    path.write_text(f"def command(\n{options}) -> None:\n    \"\"\"Doc.\"\"\"\n    pass\n\n\ndef long():\n{body}")
    assert [f.split(" ")[0] for f in _long_functions(path)] == ["long"]
