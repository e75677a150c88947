"""The package's layering: no import runs up a floor, the stages do not import each other, and only
``renderer/`` imports moderngl. Checked on the source (every import statement, lazy ones inside
functions too) and by importing each stage alone in a fresh interpreter."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import skinrender

SOURCE = Path(skinrender.__file__).parent

# Bottom to top. A unit (a top-level module or subpackage of skinrender) may import the floors
# below its own, and units of its own floor only from "assembly" upwards.
FLOORS = {
    "floor": {
        "errors",
        "options",
        "limits",
        "colour",
        "maths",
        "asset",
        "job",
        "timing",
        "progress",
        "pages",
        "inputs",
        "image_decode",
        "terminal",
        "atomic",
        "png",
    },
    "stages": {"gltf", "bvh", "anim", "camera", "output", "renderer", "golden"},
    "assembly": {
        "drawlist",
        "facing",
        "loading",
        "posing",
        "pipeline",
        "posefile",
        "dancer",
        "api",
        "review",
        "timeline_spec",
        "rolemap",
    },
    "batch": {"batch"},
    "cli": {"cli", "__main__"},
}
ORDER = list(FLOORS)
FLOOR_OF = {unit: floor for floor, units in FLOORS.items() for unit in units}
ISOLATED = ("stages",)  # a floor whose units must not import each other


def unit_of(path: Path) -> str:
    parts = path.relative_to(SOURCE).with_suffix("").parts
    return parts[0]


def imports(path: Path) -> set[str]:
    """The skinrender units and third-party top-level modules that ``path`` imports anywhere."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "skinrender" and len(parts) > 1:
                candidate = parts[1]
                if (SOURCE / candidate).is_dir() or (SOURCE / f"{candidate}.py").is_file():
                    found.add(candidate)
            elif parts[0] != "skinrender":
                found.add(parts[0])
    return found


MODULES = sorted(p for p in SOURCE.rglob("*.py") if p.name != "__init__.py" or p.parent != SOURCE)


def test_every_unit_has_a_floor():
    units = {unit_of(p) for p in MODULES}
    assert units - set(FLOOR_OF) == set(), "add the new module to FLOORS"


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SOURCE)) for p in MODULES])
def test_no_import_runs_up_or_across(path):
    unit = unit_of(path)
    floor = ORDER.index(FLOOR_OF[unit])
    for other in imports(path) & set(FLOOR_OF):
        if other == unit:
            continue
        other_floor = ORDER.index(FLOOR_OF[other])
        assert other_floor <= floor, f"{path.name} ({unit}) imports {other}, a floor above it"
        if other_floor == floor:
            assert FLOOR_OF[unit] not in ISOLATED, f"{path.name} ({unit}) imports {other} on its own floor"


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SOURCE)) for p in MODULES])
def test_only_the_renderer_imports_moderngl(path):
    if unit_of(path) != "renderer":
        assert "moderngl" not in imports(path)


@pytest.mark.parametrize(
    "module, forbidden",
    [
        (
            "skinrender.anim",
            ("skinrender.gltf", "skinrender.renderer", "skinrender.cli", "skinrender.batch", "moderngl"),
        ),
        (
            "skinrender.gltf",
            ("skinrender.anim", "skinrender.renderer", "skinrender.cli", "skinrender.batch", "moderngl"),
        ),
        (
            "skinrender.bvh",
            ("skinrender.gltf", "skinrender.anim", "skinrender.renderer", "skinrender.cli", "moderngl"),
        ),
        ("skinrender.job", ("skinrender.gltf", "skinrender.anim", "skinrender.renderer", "skinrender.cli")),
        ("skinrender.output", ("skinrender.gltf", "skinrender.anim", "skinrender.renderer", "moderngl")),
        ("skinrender.pipeline", ("skinrender.cli", "skinrender.batch", "moderngl")),
        ("skinrender.batch", ("skinrender.cli", "moderngl")),
        ("skinrender.errors", ("numpy",)),
    ],
)
def test_importing_a_layer_alone_pulls_in_nothing_above_it(module, forbidden):
    code = f"import sys, {module}; print(' '.join(sorted(sys.modules)))"
    loaded = set(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    )
    assert {
        name
        for name in loaded
        if name.split(".")[0] in forbidden or name in forbidden or any(name.startswith(f + ".") for f in forbidden)
    } == set()
