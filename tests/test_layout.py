"""The house rules of the code's layout: one direction of dependency (jaxheli never imports
optim; no import cycles, function-level imports included), public names that never shadow a
module, docs whose dotted names resolve, and no lab notebook in code or docs."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import jaxheli

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("jaxheli", "optim")


def _modules() -> dict[str, Path]:
    """Every module of the two packages: dotted name -> file."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if "examples" in parts:
                continue
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports, at module level and inside functions."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            found.add(mod)
            for a in node.names:  # ``from jaxheli import validity``: the submodule
                if f"{mod}.{a.name}" in MODULES:
                    found.add(f"{mod}.{a.name}")
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def test_jaxheli_never_imports_optim():
    for name, deps in GRAPH.items():
        if name.split(".")[0] == "jaxheli":
            bad = sorted(d for d in deps if d.split(".")[0] == "optim")
            assert not bad, f"{name} imports {bad}"


def test_no_import_cycles():
    # a module's own package __init__ is not an import of it (Python runs it first anyway)
    def edges(name):
        return {d for d in GRAPH[name] if not name.startswith(d + ".")}

    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(edges(n)):
            if state.get(d) == 1:
                cycle = stack[stack.index(d) :] + [d]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in sorted(GRAPH):
        if n not in state:
            visit(n)


def test_optim_uses_only_public_jaxheli_names():
    for name, path in MODULES.items():
        if not name.startswith("optim"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("jaxheli"):
                assert not any(p.startswith("_") for p in node.module.split(".")), (
                    name,
                    node.module,
                )
                assert not any(a.name.startswith("_") for a in node.names), (name, node.module)


def test_no_public_name_shadows_a_submodule():
    for info in pkgutil.walk_packages(jaxheli.__path__, "jaxheli."):
        parent_name, _, short = info.name.rpartition(".")
        if short.startswith("_"):
            continue
        parent = importlib.import_module(parent_name)
        if short == "plot" and parent is jaxheli:
            pytest.importorskip("matplotlib")
        module = importlib.import_module(info.name)
        assert getattr(parent, short) is module, f"{parent_name}.{short} is not the module"


def test_every_public_module_declares_its_names():
    for info in pkgutil.walk_packages(jaxheli.__path__, "jaxheli."):
        if any(p.startswith("_") for p in info.name.split(".")[1:]) or info.name.endswith("plot"):
            continue
        module = importlib.import_module(info.name)
        names = getattr(module, "__all__", None)
        assert names is not None, f"{info.name} has no __all__"
        for n in names:
            assert hasattr(module, n), f"{info.name}.__all__ names {n!r}, which it lacks"


DOCS = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    ROOT / "benchmarks" / "README.md",
]
DOTTED = re.compile(r"`(jaxheli(?:\.[A-Za-z_][A-Za-z0-9_]*)+)")


def _resolve(dotted: str):
    """The object a dotted name in the docs means: attributes first (``jaxheli.roots`` is the
    function), a submodule import only where there is no such attribute."""
    parts = dotted.split(".")
    obj = importlib.import_module(parts[0])
    for i, p in enumerate(parts[1:], start=1):
        if hasattr(obj, p):
            obj = getattr(obj, p)
        else:
            obj = importlib.import_module(".".join(parts[: i + 1]))
    return obj


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_dotted_names_in_the_docs_resolve(doc):
    pytest.importorskip("matplotlib")  # the docs name jaxheli.plot's functions too
    for dotted in sorted(set(DOTTED.findall(doc.read_text()))):
        try:
            _resolve(dotted)
        except (ImportError, AttributeError) as exc:
            pytest.fail(f"{doc.name}: `{dotted}` does not resolve ({exc})")


SOURCES = [
    p
    for pattern in (
        "jaxheli/**/*.py",
        "optim/**/*.py",
        "benchmarks/*.py",
        "tools/*.py",
        "*.md",
        "docs/*.md",
        "benchmarks/*.md",
    )  # fmt: skip
    for p in ROOT.glob(pattern)
]


def test_no_issue_numbers_or_dates_in_code_and_docs():
    issue = re.compile(r"\bissues? \d+\b|\bissue #\d+", re.IGNORECASE)
    date = re.compile(r"\b20\d\d-\d\d-\d\d\b")
    for path in SOURCES:
        if path.name == "CHANGELOG.md":
            continue
        text = path.read_text()
        assert not issue.search(text), f"{path.relative_to(ROOT)}: {issue.search(text)[0]!r}"
        assert not date.search(text), f"{path.relative_to(ROOT)}: {date.search(text)[0]!r}"


def test_readme_is_for_users_not_a_lab_notebook():
    text = (ROOT / "README.md").read_text()
    for needle in ("load average", "earlier run", "this session", "measured here", "targets of"):
        assert needle not in text.lower(), needle
    assert len(text.splitlines()) < 220
