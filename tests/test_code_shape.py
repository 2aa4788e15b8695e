"""The code's shape (docs/architecture.md, issue 12): no function or method of cyclomatic
complexity above 20 and no source file over 600 lines in amsim/ or amgcs/.

The same figures as ``radon cc -s -n D amsim amgcs`` (which prints nothing when this passes)
and ``wc -l``; radon is in the ``test`` extra.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.helpers.file_order import SLOW_FILES_FIRST, file_rank
from tests.helpers.sitl import ROOT

radon_complexity = pytest.importorskip("radon.complexity")
Class = pytest.importorskip("radon.visitors").Class

MAX_COMPLEXITY = 20  # radon rank C at most; D (21-30) and worse are refused
MAX_LINES = 600
PACKAGES = ("amsim", "amgcs")


def sources() -> list[Path]:
    files = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))
    assert len(files) > 20, "no sources found: wrong root?"
    return files


def blocks(tree) -> list:
    """Every function and method :func:`cc_visit` returns, with their closures and the
    methods of nested classes (it lists a class's own methods beside the class)."""
    out = []
    for b in tree:
        if isinstance(b, Class):
            for inner in b.inner_classes:
                out.extend(blocks([*inner.methods, *inner.inner_classes]))
        else:
            out.append(b)
            out.extend(blocks(b.closures))
    return out


def test_no_function_over_complexity_20():
    offenders = []
    for path in sources():
        tree = radon_complexity.cc_visit(path.read_text(encoding="utf-8"))
        for b in blocks(tree):
            if b.complexity > MAX_COMPLEXITY:
                rank = radon_complexity.cc_rank(b.complexity)
                offenders.append(f"{path.relative_to(ROOT)}:{b.lineno} {b.fullname} "
                                 f"{rank} ({b.complexity})")
    assert not offenders, "complexity above 20:\n" + "\n".join(offenders)


def test_no_source_file_over_600_lines():
    long = []
    for path in sources():
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES:
            long.append(f"{path.relative_to(ROOT)}: {n} lines")
    assert not long, f"over {MAX_LINES} lines:\n" + "\n".join(long)


def test_the_check_can_fail():
    """A function of complexity 21 is seen (ranked D), so is a closure inside a method."""
    ifs = "".join(f"    if x == {i}:\n        return {i}\n" for i in range(20))
    (b,) = blocks(radon_complexity.cc_visit(f"def f(x):\n{ifs}    return -1\n"))
    assert (b.complexity, radon_complexity.cc_rank(b.complexity)) == (21, "D")
    nested = "class A:\n    class B:\n        def m(self, x):\n            def inner(x):\n" + \
        "".join("    " * 3 + line + "\n" for line in ifs.splitlines()) + \
        "                return -1\n            return inner(x)\n"
    found = {b.fullname: b.complexity for b in blocks(radon_complexity.cc_visit(nested))}
    assert found.get("inner") == 21, found


_CROSS_IMPORT = re.compile(r"^\s*(?:from|import)\s+(tests\.(?:test_\w+|conftest)|benchmarks)\b", re.M)


def test_tests_share_helpers_not_each_other():
    """Shared test code lives in tests/helpers: no test module imports another test module,
    the conftest or benchmarks/."""
    found = [f"{path.relative_to(ROOT)}: {m.group(1)}"
             for path in sorted((ROOT / "tests").rglob("*.py"))
             for m in _CROSS_IMPORT.finditer(path.read_text(encoding="utf-8"))]
    assert not found, "import tests.helpers instead:\n" + "\n".join(found)
    assert _CROSS_IMPORT.search("    from tests.test_external_tools import MavProxy\n")


def test_the_slow_files_run_first_and_exist():
    """tests/helpers/file_order.py names test files that exist (a renamed file would silently
    lose its early start), each once, and sorts them first, in that order."""
    names = sorted(p.name for p in (ROOT / "tests").glob("test_*.py"))
    assert set(SLOW_FILES_FIRST) <= set(names), set(SLOW_FILES_FIRST) - set(names)
    assert len(set(SLOW_FILES_FIRST)) == len(SLOW_FILES_FIRST)
    ordered = sorted(names, key=file_rank)
    assert ordered[:len(SLOW_FILES_FIRST)] == list(SLOW_FILES_FIRST)
    assert ordered[len(SLOW_FILES_FIRST):] == [n for n in names if n not in SLOW_FILES_FIRST]
