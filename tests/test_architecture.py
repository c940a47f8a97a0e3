"""The package's layers and the one-way direction of their imports (docs/architecture.md).

Every ``import`` of a modelgen module (at module level or inside a function: a function-local
import that ran against the layers would only hide a cycle) must point to the same layer or a
lower one. The layers, bottom up, are listed in :data:`LAYERS`; ``modelgen/__init__.py`` (the
public façade), ``__main__`` and ``mechanics.py`` (the frozen vehicle-file API) stand outside.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "modelgen"
#: Bottom up: a module may import its own layer and the ones before it.
LAYERS = ("errors", "io", "metrics", "model", "observers", "codegen", "runtime", "world",
          "estimation", "identification", "ecu", "fleet", "analysis", "cli")
FACADE = {"modelgen", "modelgen.__main__", "modelgen.mechanics"}
#: The only layers allowed to import CasADi: the code generator and the identification (its
#: IPOPT fits), both offline tools.
CASADI_LAYERS = ("codegen", "identification")


def layer_of(module: str) -> str | None:
    """The layer of a dotted module name (None for the façade and compiled modules)."""
    parts = module.split(".")
    if module in FACADE or len(parts) < 2 or parts[1].startswith("_"):
        return None
    return parts[1].removesuffix(".py")


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        out[name] = path
    return out


def imports(path: Path, name: str) -> list[tuple[int, str]]:
    """(line, imported modelgen module) of every import in a file, local ones included."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            found.append((node.lineno, target))
    return [(line, t) for line, t in found if t == "modelgen" or t.startswith("modelgen.")]


def test_every_module_is_in_a_layer():
    unknown = sorted(n for n in modules() if layer_of(n) is not None and
                     layer_of(n) not in LAYERS)
    assert not unknown, f"modules outside the documented layers: {unknown}"


@pytest.mark.parametrize("name", sorted(modules()))
def test_imports_run_down_the_layers(name):
    path = modules()[name]
    mine = layer_of(name)
    if mine is None:
        return
    wrong = []
    for line, target in imports(path, name):
        theirs = layer_of(target)
        if theirs is None:
            if target == "modelgen":
                # `from modelgen import __version__` (or the compiled `_core`) only: the
                # façade's lazy names are above every layer.
                source = path.read_text(encoding="utf-8").splitlines()[line - 1]
                if "__version__" not in source and "_core" not in source:
                    wrong.append((line, target))
            continue
        if LAYERS.index(theirs) > LAYERS.index(mine):
            wrong.append((line, target))
    assert not wrong, (f"{path.relative_to(ROOT)} ({mine}) imports upward: "
                       + ", ".join(f"line {n}: {t}" for n, t in wrong))


def test_only_codegen_imports_casadi():
    offenders = []
    for name, path in modules().items():
        text = path.read_text(encoding="utf-8")
        if re.search(r"^\s*(import casadi|from casadi)", text, re.M) and \
                layer_of(name) not in CASADI_LAYERS:
            offenders.append(name)
    assert not offenders, f"CasADi imported outside {CASADI_LAYERS}: {offenders}"


def test_the_checker_sees_an_upward_import(tmp_path):
    """The checker itself: an upward import in a synthetic module is reported."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from modelgen.cli import main\n", encoding="utf-8")
    found = imports(bad, "modelgen.model.bad")
    assert found == [(2, "modelgen.cli")]
    assert LAYERS.index(layer_of("modelgen.cli.main")) > LAYERS.index(layer_of("modelgen.model"))


def test_no_module_branches_on_a_vehicle_name():
    """Vehicle knowledge lives in vehicle files: no comparison with a built-in's name elsewhere."""
    from modelgen.model.library import VEHICLES

    names = "|".join(map(re.escape, VEHICLES))
    compared = re.compile(rf"""(==|!=|\bin\b)\s*\(?\s*["']({names})["']""")
    prefix = re.compile(r"""startswith\(\s*["']([A-Za-z0-9_]+)["']""")
    hits = []
    for name, path in modules().items():
        if name.startswith("modelgen.model.vehicles"):
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            started = [m.group(1) for m in prefix.finditer(line)]
            if compared.search(line) or any(v.startswith(s) for s in started for v in VEHICLES):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
