"""The import layers of the packages (docs/layout.md): every import of ours, at module level
or inside a function, points to the same floor or one below, never up; within a floor, only
inside the same subpackage. No ``TYPE_CHECKING`` import hides a cycle, and no benchmark
imports a trainer or a private name."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGES = ("hand_models", "object_models", "learned", "diagrams", "mujoco_judge")
# What the MuJoCo judge may take from Drake's side: protocol numbers and reason names only.
MUJOCO_JUDGE_FROM_DIAGRAMS = ("diagrams.station.config", "diagrams.protocol.outcome")
# Floors inside a package, lowest first; a module not listed lies in the floor of its subpackage.
FLOORS = {
    "learned": [("config_io", "tensor_files", "threads", "classifier_metrics", "provenance"), ("pretrained",),
                ("points", "datasets"), ("where2grasp", "tactile", "completion"), ("diffusion",), ("refiner",),
                ("shipped",), ("training",)],
    "diagrams": [("systems", "figures"), ("station",), ("protocol",), ("methods",), ("pipeline",), ("runs",),
                 ("demo",), ("cli",)],
}


def modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if "lcmtypes" not in path.parts:
                yield path


def imported(path: Path):
    """(line, module name) of every import of our packages in ``path``."""
    for node in ast.walk(ast.parse(path.read_text())):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
        for name in names:
            if name.split(".")[0] in PACKAGES:
                yield node.lineno, name


def place(module: str) -> tuple[int, int, str]:
    """(package floor, floor inside the package, subpackage or module) of a dotted module name;
    a package's own ``__init__`` lies above its floors, a package without floors is one floor."""
    package, *rest = module.split(".")
    floors = FLOORS.get(package, [])
    sub = rest[0] if rest else ""
    if not floors:
        return PACKAGES.index(package), 0, ""
    if not sub:
        return PACKAGES.index(package), len(floors), ""
    for index, names in enumerate(floors):
        if sub in names:
            return PACKAGES.index(package), index, sub
    raise AssertionError(f"{module}: '{sub}' has no floor in FLOORS")


def module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


@pytest.mark.parametrize("path", list(modules()), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_never_run_up_a_floor(path):
    here = place(module_name(path))
    for line, name in imported(path):
        there = place(name)
        where = f"{path.relative_to(ROOT)}:{line} imports {name}"
        assert there[:2] <= here[:2], f"{where}: a higher floor"
        assert there[:2] != here[:2] or there[2] == here[2], f"{where}: another part of the same floor"


def test_the_mujoco_judge_takes_only_protocol_numbers_and_reason_names_from_diagrams():
    for path in sorted((ROOT / "mujoco_judge").rglob("*.py")):
        for line, name in imported(path):
            if name.split(".")[0] == "diagrams":
                assert name in MUJOCO_JUDGE_FROM_DIAGRAMS, f"{path.relative_to(ROOT)}:{line} imports {name}"


def test_no_type_checking_imports():
    hidden = [str(p.relative_to(ROOT)) for p in modules() if "TYPE_CHECKING" in p.read_text()]
    assert hidden == []


def test_benchmarks_import_no_trainer_and_no_private_name():
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in PACKAGES:
                assert not node.module.startswith("learned.training"), f"{path.name} imports {node.module}"
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{path.name} imports {private} from {node.module}"


def test_the_floors_name_every_subpackage():
    for package, floors in FLOORS.items():
        listed = {name for names in floors for name in names}
        present = {p.stem if p.is_file() else p.name for p in (ROOT / package).iterdir()
                   if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
        assert present == listed, f"{package}: {sorted(present ^ listed)}"
