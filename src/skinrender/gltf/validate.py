"""The glTF rules skinrender relies on, checked on the JSON before any array is decoded.

``validate(root)`` returns every problem as ``(json_path, message)``; the loader raises them
together as one GltfValidationError. Data-dependent rules (index ranges, key times) are checked
where the data is decoded, in ``build_*``.
"""

from __future__ import annotations

from skinrender.errors import UnsupportedFeatureError
from skinrender.gltf.accessors import FLOAT, TYPE_SIZES, accessor_issues, buffer_view_issues
from skinrender.gltf.build_lights import light_issues
from skinrender.gltf.decode_draco import draco_decoded_sizes, draco_issues
from skinrender.gltf.decode_meshopt import meshopt_decoded_sizes, meshopt_issues
from skinrender.gltf.schema import Issues, check_schema
from skinrender.gltf.texture_sources import BASISU, texture_source_issues
from skinrender.limits import Limits, check_budget, check_limit

__all__ = ["SUPPORTED_EXTENSIONS", "check_extensions", "check_limits", "morph_target_count", "node_parents", "validate"]

# Only what skinrender implements. KHR_mesh_quantization only widens the accessor types allowed
# for attributes, which the accessor reader decodes anyway.
SUPPORTED_EXTENSIONS = frozenset(
    {
        "KHR_materials_emissive_strength",
        "KHR_materials_ior",
        "KHR_materials_specular",
        "KHR_materials_unlit",
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "KHR_draco_mesh_compression",
        "KHR_lights_punctual",
        "EXT_meshopt_compression",
        "EXT_texture_webp",
    }
)
# What to tell the user about a required extension that is refused, where there is more to say.
REFUSAL_HINTS = {
    BASISU: "KTX2 (Basis Universal) and cannot be decoded without the optional transcoder: install it "
    "(pip install 'skinrender[ktx2]') or re-export with PNG, JPEG or WebP textures "
    "(`skinrender info` still describes the file)"
}
ATTRIBUTE_TYPES = {
    "POSITION": ("VEC3",),
    "NORMAL": ("VEC3",),
    "TANGENT": ("VEC4",),
    "TEXCOORD": ("VEC2",),
    "COLOR": ("VEC3", "VEC4"),
    "JOINTS": ("VEC4",),
    "WEIGHTS": ("VEC4",),
}
OUTPUT_TYPES = {"translation": "VEC3", "scale": "VEC3", "rotation": "VEC4", "weights": "SCALAR"}


def validate(root: dict) -> Issues:
    """Return all issues of the glTF object ``root`` (schema first; the rest needs a sound schema)."""
    issues = check_schema(root)
    if issues:
        return issues
    issues += node_parents(root)[1]
    for i in range(len(root.get("bufferViews", []))):
        issues += buffer_view_issues(root, i)
    for i in range(len(root.get("accessors", []))):
        issues += accessor_issues(root, i)
    issues += meshopt_issues(root) + draco_issues(root) + texture_source_issues(root)
    issues += _mesh_issues(root) + _node_issues(root) + _skin_issues(root) + _animation_issues(root)
    issues += light_issues(root)
    return issues


MAX_CYCLE_SHOWN = 8  # nodes of a cycle named in its message; a longer one is abridged


def node_parents(root: dict) -> tuple[list[int], Issues]:
    """Return (parent glTF index of each node or -1, issues: two parents, cycles, non-root scene nodes)."""
    nodes = root.get("nodes", [])
    parent = [-1] * len(nodes)
    issues: Issues = []
    for i, node in enumerate(nodes):
        for k, child in enumerate(node.get("children", [])):
            where = f"nodes[{i}].children[{k}]"
            if child == i:
                issues.append((where, f"node {i} is its own child"))
            elif parent[child] == i:
                issues.append((where, f"node {child} is listed twice among the children of node {i}"))
            elif parent[child] != -1:
                issues.append((where, f"node {child} has two parents (nodes {parent[child]} and {i})"))
            else:
                parent[child] = i
    reached = [p == -1 for p in parent]
    frontier = [i for i, root_node in enumerate(reached) if root_node]
    while frontier:  # one pass per depth level, over that level's nodes only: linear in all
        frontier = [c for i in frontier for c in nodes[i].get("children", []) if not reached[c] and parent[c] == i]
        for c in frontier:
            reached[c] = True
    # Nodes no root reaches hang off a cycle. Walk up from each once (linear: every node is
    # walked over at most once); a walk that meets its own trail has found the cycle.
    done = reached[:]
    for start in range(len(nodes)):
        if done[start]:
            continue
        trail: dict[int, int] = {}
        node = start
        while node != -1 and not done[node] and node not in trail:
            trail[node] = len(trail)
            node = parent[node]
        if node in trail:
            chain = list(trail)
            cycle = chain[trail[node] :][::-1]  # parent -> child order
            first = cycle.index(min(cycle))
            cycle = cycle[first:] + cycle[:first]
            long = len(cycle) > MAX_CYCLE_SHOWN
            shown = [*cycle[:3], "...", *cycle[-2:], cycle[0]] if long else [*cycle, cycle[0]]
            text = " -> ".join(map(str, shown)) + (f" ({len(cycle):,} nodes)" if len(cycle) > MAX_CYCLE_SHOWN else "")
            issues.append((f"nodes[{cycle[0]}].children", f"cycle in the node hierarchy: {text}"))
        for visited in trail:
            done[visited] = True
    for s, scene in enumerate(root.get("scenes", [])):
        for k, n in enumerate(scene.get("nodes", [])):
            if parent[n] != -1:
                issues.append((f"scenes[{s}].nodes[{k}]", f"node {n} is not a root (its parent is node {parent[n]})"))
    return parent, issues


def morph_target_count(root: dict, mesh_index: int) -> int:
    """Number of morph targets of a mesh (that of its first primitive; validate checks they agree)."""
    return len(root["meshes"][mesh_index]["primitives"][0].get("targets", []))


def _accessor(root: dict, index: int) -> dict:
    return root["accessors"][index]


def _mesh_issues(root: dict) -> Issues:
    issues: Issues = []
    for m, mesh in enumerate(root.get("meshes", [])):
        targets = morph_target_count(root, m)
        if "weights" in mesh and len(mesh["weights"]) != targets:
            issues.append((f"meshes[{m}].weights", f"has {len(mesh['weights'])} values for {targets} morph targets"))
        for p, prim in enumerate(mesh["primitives"]):
            where = f"meshes[{m}].primitives[{p}]"
            attrs = prim["attributes"]
            if "POSITION" not in attrs:
                issues.append((f"{where}.attributes.POSITION", "required by skinrender but missing"))
                continue
            count = _accessor(root, attrs["POSITION"])["count"]
            for name, index in attrs.items():
                acc = _accessor(root, index)
                semantic = (
                    name.split("_")[0] if name.startswith(("TEXCOORD_", "COLOR_", "JOINTS_", "WEIGHTS_")) else name
                )
                allowed = ATTRIBUTE_TYPES.get(semantic)
                if allowed and acc["type"] not in allowed:
                    issues.append(
                        (
                            f"{where}.attributes.{name}",
                            f"accessors[{index}] is {acc['type']}, expected {' or '.join(allowed)}",
                        )
                    )
                if acc["count"] != count:
                    issues.append(
                        (
                            f"{where}.attributes.{name}",
                            f"accessors[{index}] has {acc['count']} elements, POSITION has {count}",
                        )
                    )
                if semantic == "JOINTS" and (acc["componentType"] not in (5121, 5123) or acc.get("normalized")):
                    issues.append(
                        (f"{where}.attributes.{name}", "joints must be unsigned 8- or 16-bit integers, not normalized")
                    )
                if semantic in ("WEIGHTS", "COLOR") and acc["componentType"] != FLOAT and not acc.get("normalized"):
                    issues.append((f"{where}.attributes.{name}", "must be float or normalized 8/16-bit integers"))
            for n in ("0", "1"):
                if ("JOINTS_" + n in attrs) != ("WEIGHTS_" + n in attrs):
                    issues.append((f"{where}.attributes", f"JOINTS_{n} and WEIGHTS_{n} must be given together"))
            if "JOINTS_1" in attrs and "JOINTS_0" not in attrs:
                issues.append((f"{where}.attributes", "JOINTS_1 without JOINTS_0"))
            if "indices" in prim:
                acc = _accessor(root, prim["indices"])
                if acc["type"] != "SCALAR" or acc["componentType"] not in (5121, 5123, 5125) or acc.get("normalized"):
                    issues.append(
                        (f"{where}.indices", f"accessors[{prim['indices']}] must be SCALAR unsigned integers")
                    )
            prim_targets = prim.get("targets", [])
            if len(prim_targets) != targets:
                issues.append((f"{where}.targets", f"has {len(prim_targets)} morph targets, primitive 0 has {targets}"))
            for t, target in enumerate(prim_targets):
                for name, index in target.items():
                    acc = _accessor(root, index)
                    if acc["count"] != count or acc["type"] != "VEC3":
                        issues.append(
                            (f"{where}.targets[{t}].{name}", f"accessors[{index}] must be VEC3 with {count} elements")
                        )
    return issues


def _node_issues(root: dict) -> Issues:
    issues: Issues = []
    for i, node in enumerate(root.get("nodes", [])):
        targets = morph_target_count(root, node["mesh"]) if "mesh" in node else 0
        if "weights" in node and len(node["weights"]) != targets:
            issues.append((f"nodes[{i}].weights", f"has {len(node['weights'])} values for {targets} morph targets"))
        if "skin" not in node:
            continue
        if "mesh" not in node:
            issues.append((f"nodes[{i}].skin", "given on a node without a mesh"))
            continue
        for p, prim in enumerate(root["meshes"][node["mesh"]]["primitives"]):
            if "JOINTS_0" not in prim["attributes"]:
                issues.append((f"nodes[{i}].skin", f"meshes[{node['mesh']}].primitives[{p}] has no JOINTS_0/WEIGHTS_0"))
    return issues


def _skin_issues(root: dict) -> Issues:
    issues: Issues = []
    for s, skin in enumerate(root.get("skins", [])):
        joints = skin["joints"]
        if len(set(joints)) != len(joints):
            issues.append((f"skins[{s}].joints", "lists a node more than once"))
        if "inverseBindMatrices" in skin:
            index = skin["inverseBindMatrices"]
            acc = _accessor(root, index)
            if acc["type"] != "MAT4" or acc["componentType"] != FLOAT:
                issues.append((f"skins[{s}].inverseBindMatrices", f"accessors[{index}] must be MAT4 float"))
            if acc["count"] != len(joints):
                issues.append(
                    (
                        f"skins[{s}].inverseBindMatrices",
                        f"accessors[{index}] has {acc['count']} matrices for {len(joints)} joints",
                    )
                )
    return issues


def _animation_issues(root: dict) -> Issues:
    issues: Issues = []
    nodes, accessors = root.get("nodes", []), root.get("accessors", [])
    for a, anim in enumerate(root.get("animations", [])):
        label = f"animation {anim['name']!r}" if "name" in anim else f"animation {a}"
        samplers = anim["samplers"]
        # JSON paths are formatted only for an issue: files have thousands of channels, few issues.
        for c, channel in enumerate(anim["channels"]):
            s = channel["sampler"]
            if s >= len(samplers):
                issues.append(
                    (
                        f"animations[{a}].channels[{c}].sampler",
                        f"index {s} out of range ({label} has {len(samplers)} samplers)",
                    )
                )
                continue
            node, path = channel["target"]["node"], channel["target"]["path"]
            sampler = samplers[s]
            components = 1
            if path == "weights":
                components = morph_target_count(root, nodes[node]["mesh"]) if "mesh" in nodes[node] else 0
                if components == 0:
                    issues.append(
                        (
                            f"animations[{a}].channels[{c}].target",
                            f"animates weights of node {node}, which has no morph targets",
                        )
                    )
                    continue
            inp, out = accessors[sampler["input"]], accessors[sampler["output"]]
            if inp["type"] != "SCALAR" or inp["componentType"] != FLOAT:
                issues.append(
                    (f"animations[{a}].samplers[{s}].input", f"accessors[{sampler['input']}] must be SCALAR float")
                )
            if out["type"] != OUTPUT_TYPES[path]:
                issues.append(
                    (
                        f"animations[{a}].samplers[{s}].output",
                        f"accessors[{sampler['output']}] is {out['type']}, {path} needs {OUTPUT_TYPES[path]}",
                    )
                )
            cubic = sampler.get("interpolation") == "CUBICSPLINE"
            expected = inp["count"] * (3 if cubic else 1) * components
            if out["count"] != expected:
                detail = (
                    f"{inp['count']} keys"
                    + (" x 3 (CUBICSPLINE)" if cubic else "")
                    + (f" x {components} targets" if path == "weights" else "")
                )
                issues.append(
                    (
                        f"animations[{a}].samplers[{s}].output",
                        f"accessors[{sampler['output']}] has {out['count']} values, expected {expected} ({detail})",
                    )
                )
    return issues


def check_extensions(root: dict, path: str, basisu: str = "refuse") -> list[str]:
    """Raise UnsupportedFeatureError for an unsupported extensionsRequired; return warnings for extensionsUsed.

    ``basisu`` is what is done with KHR_texture_basisu's KTX2 images: "refuse" them, "describe"
    them (only a warning then, as for an extension used) or "decode" them (it is supported).
    """
    supported = SUPPORTED_EXTENSIONS | ({BASISU} if basisu == "decode" else set())
    for name in root.get("extensionsRequired", []):
        if name not in supported and not (basisu == "describe" and name == BASISU):
            hint = f": {REFUSAL_HINTS[name]}" if name in REFUSAL_HINTS else ""
            if name == BASISU:
                hint = f": {basisu_textures(root)} {REFUSAL_HINTS[name]}"
            raise UnsupportedFeatureError(
                f"{path}: requires extension {name!r}, which skinrender does not support{hint}"
            )
    return [
        f"extensionsUsed: {name!r} is not supported and is ignored"
        for name in root.get("extensionsUsed", [])
        if name not in supported
    ]


def basisu_textures(root: dict) -> str:
    """``"textures[0] (images[2]) is"``: the textures with a KHR_texture_basisu source, for the refusal."""
    named = [
        f"textures[{t}] (images[{ext.get('source')}])"
        for t, texture in enumerate(root.get("textures", []))
        if isinstance(ext := (texture.get("extensions") or {}).get(BASISU), dict)
    ]
    return (", ".join(named) or "its textures") + (" is" if len(named) == 1 else " are")


def check_limits(root: dict, path: str, limits: Limits) -> None:
    """Raise ResourceLimitError when the JSON asks for more nodes, vertices, joints or keys than allowed."""
    check_limit(limits, "max_nodes", len(root.get("nodes", [])), path, "nodes", "nodes")
    for m, mesh in enumerate(root.get("meshes", [])):
        for p, prim in enumerate(mesh["primitives"]):
            count = _accessor(root, prim["attributes"]["POSITION"])["count"]
            check_limit(limits, "max_vertices", count, path, f"meshes[{m}].primitives[{p}]", "vertices")
    for s, skin in enumerate(root.get("skins", [])):
        check_limit(limits, "max_joints", len(skin["joints"]), path, f"skins[{s}].joints", "joints")
    accessors = root.get("accessors", [])
    for a, anim in enumerate(root.get("animations", [])):
        for s, sampler in enumerate(anim["samplers"]):
            count = accessors[sampler["input"]]["count"]
            if count > limits.max_keyframes:  # check_limit's own test: files have thousands of samplers
                check_limit(limits, "max_keyframes", count, path, f"animations[{a}].samplers[{s}].input", "keyframes")
    _check_budgets(root, path, limits)


def _decoded_bytes(root: dict, index: int) -> int:
    acc = _accessor(root, index)
    return acc["count"] * TYPE_SIZES[acc["type"]] * 4  # as AccessorReader decodes: at most 4 bytes a component


def _check_budgets(root: dict, path: str, limits: Limits) -> None:
    """The file-level sums, from the JSON alone (nothing is allocated yet)."""
    vertex_accessors: set[int] = set()
    morph_bytes = 0
    for mesh in root.get("meshes", []):
        for prim in mesh["primitives"]:
            vertex_accessors.update(prim["attributes"].values())
            if "indices" in prim:
                vertex_accessors.add(prim["indices"])
            targets = prim.get("targets", [])
            count = _accessor(root, prim["attributes"]["POSITION"])["count"]
            # (T, V, 3) float32 for POSITION, and again for NORMAL when any target has it
            planes = 1 + any("NORMAL" in target for target in targets)
            morph_bytes += len(targets) * count * 3 * 4 * planes
    vertex_bytes = sum(_decoded_bytes(root, i) for i in vertex_accessors)
    check_limit(limits, "max_vertex_bytes", vertex_bytes, path, "meshes", "bytes of decoded vertex data")
    check_limit(
        limits, "max_morph_bytes", morph_bytes, path, "meshes[*].primitives[*].targets", "bytes of morph target deltas"
    )
    inputs = {sampler["input"] for anim in root.get("animations", []) for sampler in anim["samplers"]}
    keys = sum(_accessor(root, i)["count"] for i in inputs)
    check_limit(limits, "max_animation_keys", keys, path, "animations", "animation keys in all")
    decoded = meshopt_decoded_sizes(root) + draco_decoded_sizes(root)
    check_budget(limits, "max_decoded_bytes", decoded, path, "bytes decoded from compressed data")
