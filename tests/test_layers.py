"""The package's layers, read from the source: who may import whom, and no import cycles.

``kinematics`` (pure maths) ← ``config`` ← ``teleop`` / ``validate`` / ``bringup`` ← ``solve_io``
← ``cli``; the servo layer ``armik_hardware`` (folder ``hardware/``) never imports ``armik``; it
may read the shipped data package ``armik_config`` (folder ``config/``: its default rig file).
Every import counts, also one inside a function (a lazy import hides a cycle, it does not remove
it) and one by name (``importlib.import_module("…")``, ``resources.files("…")``); only imports
under ``if TYPE_CHECKING:`` are left out, since they never run. Outside ``armik.kinematics`` no
module reaches into its private fast path, ``armik.kinematics._fast``.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Import name -> folder (the servo layer lives in ``hardware/`` and imports as ``armik_hardware``).
PACKAGES = {"armik": "armik", "armik_hardware": "hardware", "armik_config": "config"}

#: Layer -> the layers it may import (besides itself and the standard and third-party libraries).
ALLOWED = {
    "armik_config": set(),
    "armik.errors": set(),
    "armik.kinematics": {"armik.errors"},
    "armik.config": {"armik.errors", "armik.kinematics", "armik_config"},
    "armik.api": {"armik.errors", "armik.kinematics", "armik.config"},
    "armik": {"armik.api", "armik.kinematics", "armik.errors", "armik.config"},
    "armik.teleop": {"armik", "armik.errors", "armik.kinematics", "armik.config", "armik_hardware"},
    "armik.validate": {"armik", "armik.errors", "armik.kinematics", "armik.config"},
    "armik.bringup": {"armik.errors", "armik.kinematics", "armik.config", "armik_hardware"},
    "armik.describe": {"armik.errors", "armik.kinematics", "armik.config", "armik_hardware"},
    "armik.view": {
        "armik",
        "armik.errors",
        "armik.kinematics",
        "armik.config",
        "armik.teleop",
        "armik_hardware",
    },  # fmt: skip
    "armik.solve_io": {"armik.errors", "armik.kinematics", "armik.teleop", "armik.validate"},
    "armik.cli": {
        "armik",
        "armik.errors",
        "armik.kinematics",
        "armik.config",
        "armik.teleop",
        "armik.validate",
        "armik.bringup",
        "armik.describe",
        "armik.view",
        "armik.solve_io",
        "armik_hardware",
    },  # fmt: skip
    "armik_hardware": {"armik_config"},
}

#: Functions that import a module named by a string.
IMPORTING_CALLS = frozenset({"import_module", "__import__", "files"})


def modules() -> dict[str, Path]:
    found = {}
    for package, folder in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = (package, *path.relative_to(ROOT / folder).with_suffix("").parts)
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    """The nodes under ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``), never run."""
    skipped = set()
    for node in ast.walk(tree):
        test = node.test if isinstance(node, ast.If) else None
        name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
        if name == "TYPE_CHECKING":
            skipped.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skipped


def _imported_by_name(node: ast.AST) -> str | None:
    """The module a call such as ``importlib.import_module("armik.x")`` imports, if any."""
    if not isinstance(node, ast.Call) or not node.args:
        return None
    func = node.func
    name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
    first = node.args[0]
    if name in IMPORTING_CALLS and isinstance(first, ast.Constant) and isinstance(first.value, str):
        return first.value
    return None


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The project modules a module imports, at any depth, outside TYPE_CHECKING."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = _type_checking_nodes(tree)
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                package = package[: len(package) - node.level + 1]
                base = ".".join([*package, base] if base else package)
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        elif (by_name := _imported_by_name(node)) is not None:
            # a module's own package is imported before it: reading its data is no import
            targets = [] if name.startswith(f"{by_name}.") else [by_name]
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def layer_of(module: str) -> str:
    parts = module.split(".")
    if parts[0] in ("armik_hardware", "armik_config"):
        return parts[0]
    if len(parts) >= 2 and parts[1] in (
        "kinematics",
        "teleop",
        "validate",
        "bringup",
        "describe",
        "view",
    ):
        return ".".join(parts[:2])
    return module


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def test_every_module_is_in_a_layer():
    assert {layer_of(m) for m in graph()} <= set(ALLOWED)


def test_no_module_imports_a_layer_above_its_own():
    wrong = defaultdict(set)
    for module, deps in graph().items():
        mine = layer_of(module)
        for dep in deps:
            theirs = layer_of(dep)
            if theirs != mine and theirs not in ALLOWED[mine]:
                wrong[module].add(dep)
    assert not wrong, dict(wrong)


def import_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan): the import cycles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return cycles


def test_there_is_no_import_cycle():
    assert import_cycles(graph()) == []


def test_the_checker_reads_both_packages_and_finds_a_cycle():
    # It had mapped armik_hardware to a folder that does not exist (the servo layer lives in
    # hardware/), so no rule was ever checked there: a lazy cycle between two of its modules and
    # 33 undescribed dataclass fields went unseen.
    found = modules()
    assert "armik_hardware.bus" in found and "armik.kinematics.solver" in found
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_checker_sees_a_lazy_import_and_a_cycle(tmp_path):
    # The rules above are only as good as the import reader: it must see imports in functions.
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from armik_hardware.rig import Rig\n    return Rig\n")
    known = {"armik.kinematics.m": source, "armik_hardware.rig": Path("x")}
    assert imports("armik.kinematics.m", source, known) == {"armik_hardware.rig"}
    guarded = tmp_path / "g.py"
    guarded.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import armik_hardware.rig\n"
    )
    assert imports("armik.kinematics.g", guarded, {**known, "armik.kinematics.g": guarded}) == set()


def test_the_checker_sees_imports_by_name_and_code_that_runs_when_not_type_checking(tmp_path):
    # A review: `importlib.import_module("…")`, `resources.files("…")` and the body of
    # `if not TYPE_CHECKING:` (which runs) were all unseen.
    known = {"armik_hardware.rig": Path("x"), "armik_config": Path("y"), "armik.errors": Path("z")}
    source = tmp_path / "m.py"
    source.write_text(
        "import importlib\nfrom importlib import resources\nfrom typing import TYPE_CHECKING\n"
        "def f():\n    return importlib.import_module('armik_hardware.rig')\n"
        "TEXT = resources.files('armik_config') / 'rig.toml'\n"
        "if not TYPE_CHECKING:\n    import armik.errors\n"
    )
    known["armik.kinematics.m"] = source
    assert imports("armik.kinematics.m", source, known) == {
        "armik_hardware.rig", "armik_config", "armik.errors",
    }  # fmt: skip


def test_nothing_outside_kinematics_reaches_into_its_fast_path():
    # A review: seven modules outside armik.kinematics imported armik.kinematics._fast.
    reaching = {
        module: sorted(d for d in deps if d.startswith("armik.kinematics._fast"))
        for module, deps in graph().items()
        if not module.startswith("armik.kinematics")
    }
    assert {m: d for m, d in reaching.items() if d} == {}


def test_the_front_door_solves_with_the_shipped_defaults():
    import numpy as np

    import armik

    result = armik.solve([0.05, 0.35, -0.15], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], method="human")
    assert result.converged and result.method == "human"
    np.testing.assert_allclose(result.points.wrist, [0.05, 0.35, -0.15], atol=1e-6)
    assert set(armik.__all__) >= {"solve", "Solver", "HandTarget", "IKResult"}
    assert all(hasattr(armik, name) for name in armik.__all__)


def test_every_exception_class_is_raised_somewhere():
    # An exception nobody raises is an API that lies: a caller would catch it in vain.
    sources = {path: path.read_text(encoding="utf-8") for path in modules().values()}
    defined = {}
    for path, text in sources.items():
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and any(
                ast.unparse(base).endswith(("Error", "Exception", "Fault", "ServoFault"))
                for base in node.bases
            ):
                defined[node.name] = path
    never = {
        name
        for name in defined
        if not any(
            f"raise {name}(" in text or f"raise {name}\n" in text for text in sources.values()
        )
        and not any(
            f"({name})" in text or f"({name}):" in text for text in sources.values()
        )  # a base class others derive from is raised through them
    }
    assert not never, sorted(never)


def test_every_package_says_what_it_is():
    # armik/validate/__init__.py said "Placeholder." long after the package was built.
    for name, path in modules().items():
        if path.name != "__init__.py":
            continue
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        assert len(doc) > 60 and "placeholder" not in doc.lower(), name


def test_every_exception_survives_pickling_as_in_a_worker_process():
    # multiprocessing sends a worker's exception back pickled; one whose __init__ takes its
    # fields failed there with "missing 2 required positional arguments" instead of the real one.
    import pickle
    import signal

    from armik_hardware import errors as hw
    from armik_hardware.sigterm import SignalExit

    from armik.teleop.pose import MessageFieldError
    from armik.validate.reference_data import ReferenceDataError

    examples = [
        hw.RigError("rig.toml", "servo.elbow_flexion.id", "must be 1..252"),
        hw.ServoMismatchError("servos do not match", ["ID 4: no reply"]),
        hw.ServoNotResponding(4, "elbow_flexion", 0.12, "There is no status packet"),
        hw.ServoHardwareError(4, "elbow_flexion", 0x20, ("overload",)),
        hw.ServoWatchdogTripped([1, 2], ["shoulder_flexion", "shoulder_abduction"], 0.3),
        hw.ServoTorqueLost(4, "elbow_flexion"),
        hw.PortLost("/dev/ttyUSB0", "Input/output error"),
        MessageFieldError("position", "expected 3 numbers"),
        ReferenceDataError("data.csv", 7, "E_x_mm", "not a number"),
        SignalExit(signal.SIGHUP),
    ]
    for error in examples:
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is type(error) and str(again) == str(error)
        assert vars(again) == vars(error)


def _undescribed_fields(path: Path) -> list[str]:
    """Public fields of the public dataclasses in ``path`` that nothing describes.

    A field is described when the class docstring names it (an ``Attributes:`` section), a
    ``#:`` comment stands on the line above it, or a string follows it (an attribute docstring).
    """
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    missing = []
    for node in ast.walk(ast.parse(text)):
        if not isinstance(node, ast.ClassDef) or node.name.startswith("_"):
            continue
        if not any("dataclass" in ast.unparse(d) for d in node.decorator_list):
            continue
        doc = ast.get_docstring(node) or ""
        for i, item in enumerate(node.body):
            if not isinstance(item, ast.AnnAssign) or not isinstance(item.target, ast.Name):
                continue
            name = item.target.id
            if name.startswith("_") or "ClassVar" in ast.unparse(item.annotation):
                continue
            commented = lines[item.lineno - 2].strip().startswith("#:")
            following = node.body[i + 1] if i + 1 < len(node.body) else None
            documented = isinstance(following, ast.Expr) and isinstance(
                following.value, ast.Constant
            )
            if name not in doc and not commented and not documented:
                missing.append(f"{path.relative_to(ROOT)}: {node.name}.{name}")
    return missing


def test_every_public_dataclass_field_is_described():
    # 27 public dataclasses left fields undescribed (LoopSummary, JointLimits, ...). The private
    # fast path (``kinematics/_fast``) is left out: its numbers are its public twins'.
    missing = [
        m
        for name, path in modules().items()
        if not any(part.startswith("_") for part in name.split("."))
        for m in _undescribed_fields(path)
    ]
    assert not missing, missing


def test_the_servo_layer_names_the_joints_as_the_solver_does():
    # The servo layer may not import armik, so it keeps its own list of the seven names; a
    # rename on one side only would leave a joint without servo or without angle.
    from armik_hardware.rig import JOINT_NAMES as SERVO_JOINTS

    from armik.kinematics.posture import JOINT_NAMES as SOLVER_JOINTS

    assert SERVO_JOINTS == SOLVER_JOINTS
