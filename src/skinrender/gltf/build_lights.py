"""KHR_lights_punctual: the file's lights, checked on the JSON and placed by the nodes that name them.

The schema (schema.LIGHT) checks the types; ``light_issues`` the bounds the extension sets beyond
them; ``build_lights`` makes one :class:`~skinrender.asset.Light` per node of the shown scene that
names a light, so a light used by two nodes shines twice, as the extension has it.
"""

from __future__ import annotations

import math

import numpy as np

from skinrender.asset import Light, Nodes
from skinrender.gltf.schema import Issues

__all__ = ["EXTENSION", "build_lights", "light_issues"]

EXTENSION = "KHR_lights_punctual"
KINDS = ("directional", "point", "spot")
DEFAULT_OUTER_CONE = math.pi / 4


def _lights(root: dict) -> list:
    return root.get("extensions", {}).get(EXTENSION, {}).get("lights", [])


def light_issues(root: dict) -> Issues:
    """The extension's rules that the schema's types do not hold (run on a sound schema)."""
    lights = _lights(root)
    issues: Issues = []
    for i, light in enumerate(lights):
        where = f"extensions.{EXTENSION}.lights[{i}]"
        if any(c > 1.0 for c in light.get("color", ())):
            issues.append((f"{where}.color", "each component must be in [0, 1] (intensity scales the light)"))
        if "range" in light and light["range"] <= 0:
            issues.append((f"{where}.range", f"{light['range']:g} must be more than 0 (leave it out for no range)"))
        spot = light.get("spot", {})
        inner, outer = spot.get("innerConeAngle", 0.0), spot.get("outerConeAngle", DEFAULT_OUTER_CONE)
        if not 0.0 < outer <= math.pi / 2:
            issues.append((f"{where}.spot.outerConeAngle", f"{outer:g} must be more than 0 and at most pi/2 radians"))
        elif inner >= outer:
            issues.append(
                (f"{where}.spot.innerConeAngle", f"{inner:g} must be less than outerConeAngle ({outer:g}), in radians")
            )
    for n, node in enumerate(root.get("nodes", [])):
        index = node.get("extensions", {}).get(EXTENSION, {}).get("light")
        if index is not None and index >= len(lights):
            issues.append(
                (
                    f"nodes[{n}].extensions.{EXTENSION}.light",
                    f"index {index} out of range (the file has {len(lights)} lights)",
                )
            )
    return issues


def build_lights(root: dict, nodes: Nodes, warnings: list[str]) -> tuple[Light, ...]:
    """The lights the shown scene's nodes place, in sorted node order; a light of a type the
    extension does not define (a later version's) is skipped with a warning, as it asks."""
    lights = _lights(root)
    raw = root.get("nodes", [])
    out = []
    unknown: dict[str, list[int]] = {}
    for i in np.flatnonzero(nodes.in_scene):
        index = raw[nodes.gltf_index[i]].get("extensions", {}).get(EXTENSION, {}).get("light")
        if index is None:
            continue
        light = lights[index]
        if light["type"] not in KINDS:
            unknown.setdefault(light["type"], []).append(index)
            continue
        spot = light.get("spot", {})
        red, green, blue = (float(c) for c in light.get("color", (1.0, 1.0, 1.0)))
        out.append(
            Light(
                name=light.get("name") or f"light_{index}",
                kind=light["type"],
                node=int(i),
                color=(red, green, blue),
                intensity=float(light.get("intensity", 1.0)),
                range=float(light["range"]) if "range" in light else None,
                inner_cone=float(spot.get("innerConeAngle", 0.0)),
                outer_cone=float(spot.get("outerConeAngle", DEFAULT_OUTER_CONE)),
            )
        )
    for kind, indices in unknown.items():
        shown = ", ".join(str(k) for k in sorted(set(indices)))
        warnings.append(f"extensions.{EXTENSION}: light type {kind!r} (lights {shown}) is not known and is ignored")
    return tuple(out)
