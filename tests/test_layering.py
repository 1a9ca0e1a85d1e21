"""The import layering of the vip package, read from the source with `ast` (nothing is imported).

* A vip module imported inside a function is a dependency the top of the file does not show, so
  each such import says why it is local (an optional dependency, start-up time) in a comment on
  its line or the line directly above; imports in a row may share the comment above the first.
* sim ← policies ← training ← entry points: vip/sim imports nothing of vip outside vip.sim, and
  vip/policies and vip/play import neither vip.training nor vip.finetune.
"""
from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# Files whose function-body imports do not say why yet (none: every file passes)
NOT_YET_EXPLAINED: set[str] = set()
# linter directives say nothing about why an import is local
DIRECTIVE = re.compile(r"noqa(:\s*[A-Z]+\d+(\s*,\s*[A-Z]+\d+)*)?|type:\s*ignore(\[[^]]*])?|pragma:.*", re.I)


def sources() -> list[Path]:
    return sorted((ROOT / "vip").rglob("*.py"))


def module_of(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(node: ast.stmt, module: str, is_package: bool) -> list[str]:
    """The modules an import statement names (`from vip import a` names vip.a)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
    else:
        base = node.module
    if base == "vip" or node.module is None:
        return [f"{base}.{a.name}" for a in node.names]
    return [base]


def is_vip(name: str) -> bool:
    return name == "vip" or name.startswith("vip.")


def says_why(comment: str | None) -> bool:
    return comment is not None and re.search(r"[A-Za-z]{2,}", DIRECTIVE.sub("", comment.lstrip("#"))) is not None


def comments(source: str) -> tuple[dict[int, str], set[int]]:
    """{line: comment text} and the lines that hold nothing but a comment."""
    found, alone = {}, set()
    lines = source.splitlines()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            line = tok.start[0]
            found[line] = tok.string
            if not lines[line - 1][:tok.start[1]].strip():
                alone.add(line)
    return found, alone


def blocks(node: ast.AST):
    """Every statement list under `node`, without entering nested functions (walked on their own)."""
    for _, value in ast.iter_fields(node):
        if not isinstance(value, list):
            continue
        if value and all(isinstance(v, ast.stmt) for v in value):
            yield value
        for child in value:
            if isinstance(child, ast.AST) and not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield from blocks(child)


def unexplained(source: str, module: str, is_package: bool = False) -> list[int]:
    """Lines of function-body imports of vip modules without a comment saying why."""
    tree = ast.parse(source)
    found, alone = comments(source)

    def why_above(line: int) -> bool:
        return line - 1 in alone and says_why(found[line - 1])

    bad = []
    for func in ast.walk(tree):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for block in blocks(func):
            first = None  # the first statement of the current run of imports
            for stmt in block:
                if not isinstance(stmt, (ast.Import, ast.ImportFrom)):
                    first = None
                    continue
                first = first or stmt
                if not any(is_vip(m) for m in imported(stmt, module, is_package)):
                    continue
                own = any(says_why(found.get(n)) for n in range(stmt.lineno, stmt.end_lineno + 1))
                if not (own or why_above(stmt.lineno) or why_above(first.lineno)):
                    bad.append(stmt.lineno)
    return sorted(bad)


def all_imports(path: Path):
    """(line, module) of every import in a file, at any depth."""
    module = module_of(path)
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            for name in imported(node, module, path.name == "__init__.py"):
                yield node.lineno, name


def where(path: Path, line: int) -> str:
    return f"{path.relative_to(ROOT).as_posix()}:{line}: {path.read_text().splitlines()[line - 1].strip()}"


def test_function_body_imports_of_vip_say_why():
    assert all((ROOT / p).is_file() for p in NOT_YET_EXPLAINED), "an allow-listed file is gone: drop its entry"
    bad = []
    for path in sources():
        if path.relative_to(ROOT).as_posix() in NOT_YET_EXPLAINED:
            continue
        lines = unexplained(path.read_text(), module_of(path), path.name == "__init__.py")
        bad += [where(path, line) for line in lines]
    assert not bad, ("function-body imports of vip modules without a comment saying why they are local "
                     "(move them to the top of the file, or comment them):\n" + "\n".join(bad))


def test_sim_imports_nothing_above_it():
    bad = [where(path, line) for path in sources() if path.relative_to(ROOT).parts[1] == "sim"
           for line, name in all_imports(path) if is_vip(name) and not (name + ".").startswith("vip.sim.")]
    assert not bad, "vip/sim imports vip modules outside vip.sim:\n" + "\n".join(bad)


def test_policies_and_play_import_no_training():
    upward = ("vip.training", "vip.finetune")
    bad = [where(path, line) for path in sources() if path.relative_to(ROOT).parts[1] in ("policies", "play")
           for line, name in all_imports(path) if any(name == u or name.startswith(u + ".") for u in upward)]
    assert not bad, "vip/policies or vip/play imports vip.training or vip.finetune:\n" + "\n".join(bad)


def test_the_check_tells_a_reason_from_none():
    source = '''
def f():
    import os
    from vip import a
    if os:
        from . import b
    from vip.c import d  # noqa: F401
    import numpy


def g():
    # lazy: c loads torch
    import json

    from vip import c
    import vip.d  # lazy: d is slow
    x = 1
    from vip import e
    def h():
        from vip import f  # see g
'''
    assert unexplained(source, "vip.m") == [4, 6, 7, 18]
