"""Every public function documents its parameters and what it returns (numpydoc).

Public means named in a module's ``__all__``, with the public methods of the
public classes. A parameter missing from the Parameters section fails, and so
does a function that returns a value without a Returns (or Yields) section.
A class documents its constructor's parameters in its own docstring, under
Parameters or (for data classes) Attributes.
"""

import ast
import dataclasses
import importlib
import inspect
import textwrap
from pathlib import Path

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

ROOT = Path(__file__).resolve().parent.parent


def module_names():
    names = []
    for path in sorted((ROOT / "slosh").rglob("*.py")):
        rel = path.relative_to(ROOT / "slosh").with_suffix("")
        if rel.name == "__main__":
            continue
        names.append(".".join(("slosh",) + rel.parts).removesuffix(".__init__"))
    names += [f"slosh.derive.{p.stem}" for p in sorted((ROOT / "derive").glob("*.py"))
              if p.stem not in ("__init__", "__main__")]
    return names


def documented(doc, *sections):
    names = set()
    for section in sections:
        for item in doc[section]:
            names.update(n.strip().lstrip("*") for n in item.name.split(","))
    return names


def returns_value(function):
    """Whether the function's own body (not nested functions) returns a value."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(function)))
    except (OSError, TypeError):
        return False
    body = tree.body[0]
    stack = list(body.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None:
            if not (isinstance(node.value, ast.Constant) and node.value.value is None):
                return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def parameters(function, skip_first):
    names = []
    for i, p in enumerate(inspect.signature(function).parameters.values()):
        if skip_first and i == 0:
            continue
        names.append(p.name)
    return names


def problems_of_function(label, function, skip_first=False):
    doc = FunctionDoc(function)
    missing = [n for n in parameters(function, skip_first) if n not in documented(doc, "Parameters", "Other Parameters")]
    found = [f"{label}: parameter {n} not documented" for n in missing]
    if returns_value(function) and not (doc["Returns"] or doc["Yields"]):
        found.append(f"{label}: returns a value without a Returns section")
    return found


def problems_of_class(label, cls):
    found = []
    init = cls.__dict__.get("__init__")
    if init is not None or dataclasses.is_dataclass(cls):
        doc = ClassDoc(cls)
        names = documented(doc, "Parameters", "Attributes", "Other Parameters")
        signature_of = cls if dataclasses.is_dataclass(cls) else init
        skip = not dataclasses.is_dataclass(cls)
        if not issubclass(cls, BaseException):
            found += [f"{label}: parameter {n} not documented" for n in parameters(signature_of, skip) if n not in names]
    for name, member in vars(cls).items():
        if name.startswith("_") or isinstance(member, property):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            found += problems_of_function(f"{label}.{name}", member.__func__, isinstance(member, classmethod))
        elif inspect.isfunction(member):
            found += problems_of_function(f"{label}.{name}", member, skip_first=True)
    return found


def problems(module_name):
    module = importlib.import_module(module_name)
    found = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if getattr(obj, "__module__", module_name) != module_name:
            continue  # documented where it is defined
        if inspect.isclass(obj):
            found += problems_of_class(f"{module_name}.{name}", obj)
        elif inspect.isfunction(obj):
            found += problems_of_function(f"{module_name}.{name}", obj)
    return found


@pytest.mark.parametrize("module_name", module_names())
def test_public_api_is_documented(module_name):
    module = importlib.import_module(module_name)
    assert hasattr(module, "__all__"), f"{module_name} has no __all__"
    found = problems(module_name)
    assert not found, "\n".join(found)


def test_the_checker_finds_an_undocumented_parameter_and_a_missing_returns():
    def f(a, b):
        """Sum.

        Parameters
        ----------
        a : float
        """
        return a + b

    assert problems_of_function("f", f) == ["f: parameter b not documented", "f: returns a value without a Returns section"]
