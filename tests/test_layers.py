"""The import contract: layers import downward only, and the estimator a
Drake user embeds loads nothing of the simulator, the study or the CLI."""

import ast
import subprocess
import sys
from pathlib import Path

import igrip_drake

PACKAGE = Path(igrip_drake.__file__).parent

LAYERS = (
    "estimator",
    "inputs",
    "simulation",
    "visualization",
    "device",
    "app",
    "study",
    "cli",
)
"""Bottom to top: a module may import its own layer and those before it."""


def _Layer(module: str) -> str:
    parts = module.split(".")
    assert parts[0] == "igrip_drake", module
    return parts[1] if len(parts) > 1 else ""


def _Imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
            # `from igrip_drake import x` names a layer.
            if node.module == "igrip_drake":
                found += [(node.lineno, f"igrip_drake.{a.name}") for a in node.names]
    return [(line, m) for line, m in found if m.split(".")[0] == "igrip_drake"]


def _Modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        yield path, ".".join(relative.parts)


def test_every_module_is_in_a_layer():
    for _, module in _Modules():
        layer = _Layer(module)
        assert layer in LAYERS or module in (
            "igrip_drake.__init__",
            "igrip_drake.__main__",
        ), f"{module} is in no layer of {LAYERS}"


def test_layers_import_downward_only():
    upward = []
    for path, module in _Modules():
        if _Layer(module) not in LAYERS:
            continue
        rank = LAYERS.index(_Layer(module))
        for line, imported in _Imports(path):
            layer = _Layer(imported)
            if layer == "" or LAYERS.index(layer) > rank:
                upward.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {imported}")
    assert not upward, "imports upward:\n" + "\n".join(upward)


def test_the_estimator_loads_only_pydrake_numpy_and_filterpy():
    # A fresh interpreter: this one has imported everything already. Its
    # dependencies are imported first: filterpy.kalman itself loads scipy, so
    # the contract is on what the estimator adds to them.
    code = (
        "import sys\n"
        "import numpy, filterpy.kalman, pydrake.all\n"
        "before = set(sys.modules)\n"
        "import igrip_drake.estimator.diagrams.igrip_estimator\n"
        "import igrip_drake.estimator.params\n"
        "print('\\n'.join(sorted(set(sys.modules) - before)))\n"
    )
    added = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    roots = {m.split(".")[0] for m in added}
    assert roots <= {"igrip_drake"}, f"the estimator loads {sorted(roots)}"
    assert "igrip_drake.estimator.diagrams.igrip_estimator" in added
    outside = sorted(m for m in added if not m.startswith("igrip_drake.estimator"))
    assert outside == ["igrip_drake"], f"the estimator loads {outside}"
