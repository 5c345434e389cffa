"""The shape of the tree (issue 12): small modules, short functions, tests mirroring the source folders.

Module size is split by concept, not by a line count (issue 24): above
:data:`FLAG_MODULE_LINES` a module is only flagged (``python tests/test_layout.py``
lists them, for a reader to ask whether its name still says what is in it);
the test fails only above :data:`MAX_MODULE_LINES`, a size no one concept
of flatscan needs.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "flatscan"
TESTS = ROOT / "tests"
FLAG_MODULE_LINES = 420  # worth a look: "no module over ~400 lines" (issue 12), numba kernels aside
MAX_MODULE_LINES = 1000  # a hard limit, numba kernels aside
MAX_FUNCTION_LINES = 80  # "no function over ~80 lines", numba kernels aside; code lines, the docstring aside


def _numba(node) -> bool:
    """Decorated by numba (``@njit``, ``@numba.njit(...)``, ``@jit``, ``@vectorize`` ...)."""
    for d in node.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        name = d.attr if isinstance(d, ast.Attribute) else getattr(d, "id", "")
        base = getattr(d.value, "id", "") if isinstance(d, ast.Attribute) else ""
        if name in {"njit", "jit", "vectorize", "guvectorize", "stencil", "cfunc"} or base == "numba":
            return True
    return False


def _functions(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def _code_lines(f) -> int:
    """Lines of a function without its docstring (an Examples section is documentation, not logic)."""
    n = f.end_lineno - f.lineno + 1
    first = f.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        n -= first.end_lineno - first.lineno + 1
    return n


def _sources():
    return sorted(SRC.rglob("*.py"))


def _rel(p: Path) -> str:
    return p.relative_to(SRC.parent).as_posix()


def module_sizes() -> dict[str, int]:
    """Lines of every source module, numba kernels aside."""
    sizes = {}
    for p in _sources():
        text = p.read_text()
        kernel_lines = sum(f.end_lineno - f.lineno + 1 + len(f.decorator_list)
                           for f in _functions(ast.parse(text)) if _numba(f))
        sizes[_rel(p)] = len(text.splitlines()) - kernel_lines
    return sizes


def test_no_module_is_over_the_hard_limit_numba_kernels_aside():
    over = [f"{name}: {n} lines" for name, n in module_sizes().items() if n > MAX_MODULE_LINES]
    assert not over, over


def test_no_function_is_over_the_limit_numba_kernels_aside():
    over = []
    for p in _sources():
        for f in _functions(ast.parse(p.read_text())):
            n = _code_lines(f)
            if n > MAX_FUNCTION_LINES and not _numba(f):
                over.append(f"{_rel(p)}::{f.name}: {n} lines")
    assert not over, over


def test_test_folders_mirror_the_source_folders():
    strays = []
    for d in sorted(TESTS.rglob("*")):
        if not d.is_dir() or d.name == "__pycache__" or d.name.startswith("."):
            continue
        rel = d.relative_to(TESTS)
        if not (SRC / rel).is_dir():
            strays.append(rel.as_posix())
    assert not strays, f"test folders with no source folder: {strays}"


if __name__ == "__main__":
    flagged = sorted(((n, name) for name, n in module_sizes().items() if n > FLAG_MODULE_LINES), reverse=True)
    print(f"modules over {FLAG_MODULE_LINES} lines (numba kernels aside; the test fails above {MAX_MODULE_LINES}):")
    for n, name in flagged:
        print(f"  {n:5d}  {name}")
    print(f"  {len(flagged)} flagged")
