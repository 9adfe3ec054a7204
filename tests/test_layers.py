"""The architecture, enforced: a module imports only from the layers below it, and no
module imports another module's private names."""

import ast
from pathlib import Path

import hyperbary

PKG = Path(hyperbary.__file__).parent

#: Layers, bottom to top; within the applications, a module may use those listed before it.
LAYERS = [
    ("core", ["_tolerances", "_optional", "_backends.formulas", "_validate", "_backends", "linalg", "models",
              "isometries", "geodesics", "planar", "triangle", "coordinates"]),
    ("io", ["io"]),
    ("mesh", ["mesh"]),
    ("applications", ["param", "deform", "morph", "tiling", "surface"]),
    ("data", ["data"]),
    ("plot", ["plot"]),
    ("batch", ["batch"]),
    ("studio", ["studio"]),
    ("cli", ["cli"]),
    ("entry point", ["__main__"]),
]
RANK = {top: i for i, (_, tops) in enumerate(LAYERS) for top in tops}
CORE_ORDER = {top: i for i, top in enumerate(LAYERS[0][1])}
APP_ORDER = {top: i for i, top in enumerate(LAYERS[3][1])}


def _imports(path):
    """(line, imported top-level hyperbary module, imported names) of one source file."""
    rel = path.relative_to(PKG).with_suffix("")
    here = list(rel.parts)
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = here[:len(here) - node.level]
            target = base + (node.module.split(".") if node.module else [])
            names = [a.name for a in node.names]
            if not target:                                   # "from . import x" at the package root
                for n in names:
                    yield node.lineno, n, [], target + [n]
            else:
                yield node.lineno, target[0], names, target
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hyperbary"):
            parts = node.module.split(".")[1:]
            if parts:
                yield node.lineno, parts[0], [a.name for a in node.names], parts


def _key(parts):
    """The layer entry of a module path: its top-level name (``_backends.formulas`` on its own)."""
    parts = [p.removesuffix(".py") for p in parts]
    if parts[0] == "_backends" and len(parts) > 1 and parts[1] == "formulas":
        return "_backends.formulas"
    return parts[0]


def _sources():
    return [p for p in PKG.rglob("*.py") if "static" not in p.parts]


def test_every_module_imports_only_from_below():
    bad = []
    for path in _sources():
        rel = path.relative_to(PKG)
        top = _key(rel.parts)
        if top == "__init__":
            continue
        for line, _, _, parts in _imports(path):
            target = _key(parts)
            if target == top or target == "__init__" or rel.parts[0] == parts[0]:   # within one package
                continue
            r_here, r_there = RANK[top], RANK[target]
            ok = r_there < r_here or (
                r_there == r_here == 0 and CORE_ORDER[target] < CORE_ORDER[top]) or (
                r_there == r_here == 3 and APP_ORDER[target] < APP_ORDER[top])
            if not ok:
                bad.append(f"{rel}:{line} imports {target}")
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def test_no_private_names_cross_modules():
    bad = []
    for path in _sources():
        rel = path.relative_to(PKG)
        for line, _, names, target in _imports(path):
            mod = "/".join(target)
            private = [n for n in names if n.startswith("_") and n != "__version__"]
            if private and not str(rel.with_suffix("")).startswith(mod.split("/")[0] + "/") or (
                    private and str(rel.with_suffix("")) == mod):
                bad.append(f"{rel}:{line} imports {', '.join(private)} from {mod}")
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)
