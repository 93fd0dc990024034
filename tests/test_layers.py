"""The import layers of ``slosh``, read from the source with ``ast``.

Leaf modules (``errors``, ``output``: they import nothing of the package) <
``derive`` < ``generated`` < base (``plant``, ``compiled``) < ``vehicle`` <
``gnc`` < ``sim`` < ``campaign`` < ``cli``: a module imports only its own
layer and the layers before it, and nothing but the command line imports
``campaign``. So ``derive`` never imports the runtime.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LEAVES = ("errors", "output")
ORDER = ["leaf", "derive", "generated", "base", "vehicle", "gnc", "sim", "campaign", "cli"]


def layer(module):
    """Layer of a dotted module name inside the package."""
    parts = module.split(".")
    if parts[0] != "slosh":
        return None
    if len(parts) == 1:
        return "front"
    if parts[1] in ("vehicle", "gnc", "sim", "campaign", "derive", "generated"):
        return parts[1]
    if parts[1] in LEAVES:
        return "leaf"
    if parts[1] in ("cli", "__main__"):
        return "cli"
    return "base"


def modules():
    """``(dotted name, path)`` of every runtime and derive module."""
    found = []
    for path in sorted((ROOT / "slosh").rglob("*.py")):
        rel = path.relative_to(ROOT / "slosh").with_suffix("")
        found.append((".".join(("slosh",) + rel.parts).removesuffix(".__init__"), path))
    for path in sorted((ROOT / "derive").glob("*.py")):
        found.append((f"slosh.derive.{path.stem}".removesuffix(".__init__"), path))
    return found


def imports(module, path):
    """Every module named by an import statement, deferred imports included."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names.append(base)
            names += [f"{base}.{a.name}" for a in node.names]
    return names


CASES = [(m, p) for m, p in modules() if layer(m) != "front"]


@pytest.mark.parametrize("module,path", CASES, ids=[m for m, _ in CASES])
def test_imports_follow_the_layers(module, path):
    own = ORDER.index(layer(module))
    for name in imports(module, path):
        target = layer(name)
        if target is None or target == "front" or name.split(".")[-1] in ("__init__",):
            continue
        if target == "campaign":
            assert layer(module) in ("campaign", "cli"), f"{module} imports {name}: only the CLI imports campaign/"
        assert ORDER.index(target) <= own, f"{module} ({layer(module)}) imports {name} ({target}), a later layer"


def test_the_layer_reader_sees_a_violation(tmp_path):
    bad = tmp_path / "x.py"
    bad.write_text("from slosh.sim.closed_loop import run\nfrom ..campaign import batch\n")
    names = imports("slosh.vehicle.x", bad)
    assert "slosh.sim.closed_loop" in names and "slosh.campaign.batch" in names
    assert ORDER.index(layer("slosh.sim.closed_loop")) > ORDER.index(layer("slosh.vehicle.x"))


def test_front_door_exposes_the_user_api():
    import slosh

    for name in slosh.__all__:
        assert getattr(slosh, name) is not None
    assert slosh.load("default").name == "default"
    assert slosh.Plant(1).state_names[:3] == ("x_I", "y_I", "z_I")
    with pytest.raises(AttributeError):
        _ = slosh.no_such_thing
