"""One name, one meaning: no public function or class is defined at the top level of two modules.

A public name (not starting with ``_``) defined by ``def`` or ``class`` in two
modules of ``src/flatscan`` makes every import of it a guess (issue 24). The CLI's
per-command ``register``/``run`` pair is the one deliberate exception: every
``flatscan.cli.<command>`` module defines both, and ``flatscan.cli`` calls them
through the module.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "flatscan"

#: Each CLI command module defines the same two entry points.
CLI_COMMAND_PAIR = frozenset({"register", "run"})


def definitions(root: Path = SRC) -> dict[str, list[str]]:
    """``{name: [module, ...]}`` of every public top-level ``def``/``class`` under ``root``."""
    found: dict[str, list[str]] = defaultdict(list)
    for path in sorted(root.rglob("*.py")):
        module = ".".join(path.relative_to(root.parent).with_suffix("").parts)
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
                found[node.name].append(module.removesuffix(".__init__"))
    return found


def _allowed(name: str, modules: list[str]) -> bool:
    if name in CLI_COMMAND_PAIR:
        return all(m.startswith("flatscan.cli.") and m.count(".") == 2 for m in modules)
    return False


def test_no_public_name_is_defined_in_two_modules():
    twice = {n: ms for n, ms in definitions().items() if len(ms) > 1 and not _allowed(n, ms)}
    assert not twice, "\n".join(f"{n}: {', '.join(ms)}" for n, ms in sorted(twice.items()))


def test_the_walk_finds_a_name_defined_twice(tmp_path):
    pkg = tmp_path / "flatscan"
    (pkg / "cli").mkdir(parents=True)
    (pkg / "a.py").write_text("def edges(F):\n    pass\n\nclass Grid:\n    pass\n\ndef _private():\n    pass\n")
    (pkg / "b.py").write_text("def edges(F):\n    def inner():\n        pass\n\n_private = 1\n")
    (pkg / "cli" / "one.py").write_text("def register(sub):\n    pass\n\ndef run(args):\n    pass\n")
    (pkg / "cli" / "two.py").write_text("def register(sub):\n    pass\n\ndef run(args):\n    pass\n")
    (pkg / "c.py").write_text("def run():\n    pass\n")  # a `run` outside the CLI's commands counts
    found = definitions(pkg)
    assert found["edges"] == ["flatscan.a", "flatscan.b"] and "inner" not in found and "_private" not in found
    twice = {n for n, ms in found.items() if len(ms) > 1 and not _allowed(n, ms)}
    assert twice == {"edges", "run"}
