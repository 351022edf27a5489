"""The package's layer order: every import statement of ``mufric_ecu`` (function-level ones included) points
down this list or within its own layer, never up or around."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "mufric_ecu"
# Lowest first. A module may import from its own layer and from any layer before it.
LAYERS = (
    ("__init__", "constants", "errors", "jit"),
    ("resources", "models"),
    ("kernels",),
    ("canio",),
    ("dbc",),
    ("config",),
    ("estimation",),
    ("reference",),
    ("runtime",),
    ("sim",),
    ("offline",),
    ("benchmarks",),
    ("monitor",),
    ("vm",),
    ("cli",),
)
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _unit(parts) -> str:
    """The layer unit of a module path inside the package (``("dbc", "codec")`` -> ``dbc``)."""
    head = parts[0]
    return head.removesuffix(".py") if len(parts) == 1 else head


def _imports(path: Path, pkg: Path):
    """(line, target unit) of every import of a package module in ``path``."""
    rel = path.relative_to(pkg).parts
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if not (node.module or "").startswith("mufric_ecu"):
                    continue
                target = node.module.split(".")[1:]
                names = [a.name for a in node.names]
            else:
                base = list(rel[:-1])
                if node.level > 1:
                    base = base[: len(base) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
                names = [a.name for a in node.names]
            if not target:  # "from mufric_ecu import x" / "from .. import x"
                for n in names:
                    yield node.lineno, n
            else:
                yield node.lineno, target[0]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("mufric_ecu."):
                    yield node.lineno, a.name.split(".")[1]


def violations(pkg: Path = PKG):
    out, checked = [], 0
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(pkg).parts
        if rel[0] == "data":
            continue
        here = _unit(rel)
        assert here in RANK, f"{path}: package unit {here!r} has no place in LAYERS"
        for line, target in _imports(path, pkg):
            checked += 1
            target = target.removesuffix(".py")
            if target == "__version__":
                target = "__init__"
            if target not in RANK:
                out.append(f"{path.relative_to(pkg.parent)}:{line}: imports unknown unit {target!r}")
            elif RANK[target] > RANK[here]:
                out.append(f"{path.relative_to(pkg.parent)}:{line}: {here} imports {target}, a higher layer")
    return out, checked


def test_no_import_points_up_the_layers():
    bad, checked = violations()
    assert checked > 200  # the walk saw the package's imports
    assert bad == []


def test_the_check_catches_an_upward_import(tmp_path):
    # a kernel importing the runtime (a function-level import, the kind that hid cycles before)
    fake = tmp_path / "mufric_ecu"
    (fake / "kernels").mkdir(parents=True)
    (fake / "kernels" / "x.py").write_text("def f():\n    from ..runtime.cycle import Cycle\n    return Cycle\n")
    (fake / "runtime").mkdir()
    (fake / "runtime" / "cycle.py").write_text("from ..kernels import x\n")
    bad, checked = violations(fake)
    assert checked == 2
    assert len(bad) == 1 and "kernels imports runtime" in bad[0]
