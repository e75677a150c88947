"""`skinrender info MODEL [--json] [--gl]`: what a model holds, as a dict (for --json) and as text."""

from __future__ import annotations

import argparse
import json
import math
import textwrap
from typing import Any

import numpy as np

from skinrender.asset import Asset
from skinrender.bvh import Motion, is_bvh, read_bvh
from skinrender.cli.options import DANCER_NOTE, add_options, given_options
from skinrender.terminal import printable

HELP = "list a model's animations, skins and meshes"
USAGE = "[MODEL] [--json] [--gl] [options]"
EPILOG = f"""\
examples:
  skinrender info Fox.glb --json
  skinrender info --gl                 the embedded dancer, and the GL renderer in use

{DANCER_NOTE}"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_options(parser, ("model", "backend", "device", "limit"))
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--gl", action="store_true", help="also create a GL context and print its renderer")


def run(args: argparse.Namespace) -> int:
    from skinrender.job import RenderJob
    from skinrender.loading import load_model, model_label

    job = RenderJob.from_options(given_options(args))
    asset = load_model(job.model, job.limits, ktx2=True)  # a KTX2 texture is described, with a warning
    info = describe(asset, model_label(asset, job.model))
    if job.model is not None and is_bvh(job.model):
        info["motion"] = describe_motion(read_bvh(job.model, job.limits))
    if args.gl:
        from skinrender.renderer import RenderDevice

        with RenderDevice(job.backend, job.device) as device:
            info["gl"] = device.gl_info()
    if args.json:
        print(json.dumps(info, indent=2))  # json escapes control characters itself
    else:
        print(format_text(info))
        for key, value in info.get("gl", {}).items():
            print(printable(f"gl {key}: {value}"))
    return 0


JOINTS_WIDTH = 110  # the animated-joints lines of the text form wrap here


def describe(asset: Asset, label: str) -> dict:
    from skinrender.anim.roles import find_roles, missing_roles
    from skinrender.anim.rootmotion import body_joint
    from skinrender.rolemap import missing_hint

    nodes = asset.nodes
    root = body_joint(asset)
    roles = find_roles(nodes, asset.skins)
    missing = missing_roles(roles)
    return {
        "model": label,
        "generator": asset.generator,
        "nodes": nodes.count,
        "animations": [
            {
                "index": clip.index,
                "name": clip.name,
                "duration": round(clip.duration, 6),
                "channels": len(clip.channels),
                "interpolations": sorted({c.interpolation for c in clip.channels}),
                "paths": sorted({c.path for c in clip.channels}),
                # node names in hierarchy order (parents first): what a layer's mask can name
                "joints": [nodes.names[i] for i in sorted({c.node for c in clip.channels})],
            }
            for clip in asset.clips
        ],
        "skins": [
            {
                "index": i,
                "name": skin.name,
                "joints": len(skin.joints),
                "joint_names": [nodes.names[j] for j in skin.joints],
            }
            for i, skin in enumerate(asset.skins)
        ],
        "root_joint": None if root is None else nodes.names[root],  # what in-place holds without --root-joint
        "roles": {  # the humanoid roles --retarget matches another rig's motion by
            "found": {role: nodes.names[i] for role, i in roles.items()},
            "missing": missing,
            "how_to_supply": missing_hint(missing) if missing else None,
        },
        "materials": [
            {
                "index": i,
                "name": m.name,
                "alpha_mode": m.alpha_mode,
                "double_sided": m.double_sided,
                "unlit": m.unlit,
                "base_color": [round(c, 6) for c in m.base_color_factor],
                "textures": [
                    kind
                    for kind, ref in (
                        ("base_color", m.base_color_texture),
                        ("metallic_roughness", m.metallic_roughness_texture),
                        ("normal", m.normal_texture),
                        ("occlusion", m.occlusion_texture),
                        ("emissive", m.emissive_texture),
                    )
                    if ref is not None
                ],
            }
            for i, m in enumerate(asset.materials)
        ],
        "images": [
            {
                "index": i,
                "name": image.name,
                # "" for an image no texture reads (not decoded), else its size or what its KTX2 header says
                "format": image.ktx2
                or (f"{image.pixels.shape[1]}x{image.pixels.shape[0]}" if image.pixels.size else ""),
            }
            for i, image in enumerate(asset.images)
        ],
        "bounds": rest_bounds(asset),
        "meshes": [
            {
                "index": i,
                "name": mesh.name,
                "primitives": [
                    {
                        "vertices": p.vertex_count,
                        "triangles": len(p.indices) // 3,
                        "influences": 0 if p.joints is None else p.joints.shape[1],
                        "morph_targets": p.target_count,
                    }
                    for p in mesh.primitives
                ],
                "instances": sum(1 for inst in asset.instances if inst.mesh == i),
            }
            for i, mesh in enumerate(asset.meshes)
        ],
        "lights": [
            {
                "name": light.name,
                "type": light.kind,
                "node": nodes.names[light.node],
                "color": [round(c, 6) for c in light.color],
                "intensity": light.intensity,  # lux (directional), candela (point, spot)
                "range": light.range,
                **(
                    {"inner_cone_angle": light.inner_cone, "outer_cone_angle": light.outer_cone}
                    if light.kind == "spot"
                    else {}
                ),
            }
            for light in asset.lights
        ],
        "extensions": list(asset.extensions_used),
        "warnings": list(asset.warnings),
    }


def describe_motion(motion: Motion) -> dict:
    """A BVH file's joints (in file order, End Sites left out), frames and rate."""
    return {
        "joints": [name for name, end in zip(motion.names, motion.end_site) if not end],
        "end_sites": int(motion.end_site.sum()),
        "channels": len(motion.channel_node),
        "frames": motion.frame_count,
        "frame_time": motion.frame_time,
        "fps": round(1.0 / motion.frame_time, 6),
    }


def format_text(info: dict) -> str:
    """The text form of :func:`describe`, every name in it escaped for the terminal (a name is
    whatever the file's author wrote: ``ESC]52`` would write the clipboard)."""
    info = escaped(info)
    lines = [f"{info['model']}" + (f"  (generator: {info['generator']})" if info["generator"] else "")]
    anims = info["animations"]
    lines.append(f"animations ({len(anims)}):")
    for a in anims:
        lines.append(
            f"  {a['index']:<3d} {a['name']:<28s} {a['duration']:7.3f} s  {a['channels']:4d} channels  "
            f"{'/'.join(a['interpolations'])}"
        )
        lines += textwrap.wrap(
            f"animates {len(a['joints'])}: " + ", ".join(a["joints"]),
            width=JOINTS_WIDTH,
            initial_indent="      ",
            subsequent_indent="        ",
            break_on_hyphens=False,
        )
    if not anims:
        lines.append("  (none)")
    lines.append(f"skins ({len(info['skins'])}):")
    for s in info["skins"]:  # each skin's joints under its own header
        lines.append(f"  {s['index']:<3d} {s['name'] or '(unnamed)':<28s} {s['joints']} joints")
        lines += textwrap.wrap(
            ", ".join(s["joint_names"]), 100, initial_indent="      joints: ", subsequent_indent=" " * 14
        )
    if not info["skins"]:
        lines.append("  (none)")
    if info["root_joint"] is not None:
        lines.append(f"root joint (held by --root-motion in-place): {info['root_joint']}")
    roles = info["roles"]
    found = ", ".join(f"{role} = {joint}" for role, joint in roles["found"].items())
    lines += textwrap.wrap(
        f"humanoid roles ({len(roles['found'])} found, for --retarget): {found or 'none'}",
        width=JOINTS_WIDTH,
        subsequent_indent="    ",
        break_on_hyphens=False,
    )
    if roles["missing"]:
        lines += textwrap.wrap(
            f"missing required roles: {', '.join(roles['missing'])}; {roles['how_to_supply']}",
            width=JOINTS_WIDTH,
            subsequent_indent="    ",
            break_on_hyphens=False,
        )
    lines.append(f"materials ({len(info['materials'])}):")
    lines += [
        f"  {m['index']:<3d} {m['name'] or '(unnamed)':<28s} {m['alpha_mode'].lower()}"
        + (", double-sided" if m["double_sided"] else "")
        + (", unlit" if m["unlit"] else "")
        + (f", textures: {', '.join(m['textures'])}" if m["textures"] else "")
        for m in info["materials"]
    ] or ["  (none)"]
    if info["images"]:
        lines.append(f"images ({len(info['images'])}):")
    lines += [f"  {i['index']:<3d} {i['name']:<28s} {i['format'] or '(not read)'}" for i in info["images"]]
    bounds = info["bounds"]
    if bounds is not None:
        shown = {key: ", ".join(f"{v:.4g}" for v in bounds[key]) for key in ("min", "max", "size")}
        lines.append(f"bounds (rest pose): min ({shown['min']})  max ({shown['max']})  size ({shown['size']})")
    lines.append(f"meshes ({len(info['meshes'])}):")
    for m in info["meshes"]:
        prims = m["primitives"]
        verts = sum(p["vertices"] for p in prims)
        tris = sum(p["triangles"] for p in prims)
        targets = max((p["morph_targets"] for p in prims), default=0)
        extra = f", {targets} morph targets" if targets else ""
        lines.append(
            f"  {m['index']:<3d} {m['name'] or '(unnamed)':<28s} {len(prims)} primitive(s), {verts} vertices, "
            f"{tris} triangles{extra}, drawn {m['instances']}x"
        )
    if info["lights"]:  # only a scene with KHR_lights_punctual lights has the section
        lines.append(f"lights ({len(info['lights'])}, shown with --lights ...,file):")
    for light in info["lights"]:
        unit = "lx" if light["type"] == "directional" else "cd"
        reach = "" if light["range"] is None else f", range {light['range']:g}"
        cone = (
            f", cone {math.degrees(light['inner_cone_angle']):.4g}-{math.degrees(light['outer_cone_angle']):.4g} deg"
            if light["type"] == "spot"
            else ""
        )
        colour = ", ".join(f"{c:.3g}" for c in light["color"])
        lines.append(
            f"  {light['name']:<28s} {light['type']:<11s} {light['intensity']:g} {unit}, colour ({colour}){reach}"
            f"{cone}, node {light['node']}"
        )
    if info["extensions"]:
        lines.append("extensions: " + ", ".join(info["extensions"]))
    motion = info.get("motion")
    if motion is not None:
        lines.append(
            f"motion (BVH): {len(motion['joints'])} joints and {motion['end_sites']} End Sites, "
            f"{motion['frames']} frames at {motion['fps']:g} fps (Frame Time {motion['frame_time']:g} s), "
            f"{motion['channels']} channels"
        )
        lines += textwrap.wrap(
            ", ".join(motion["joints"]), JOINTS_WIDTH, initial_indent="      joints: ", subsequent_indent=" " * 14
        )
    for w in info["warnings"]:
        lines.append(f"warning: {w}")
    return "\n".join(lines)


def escaped(value: Any) -> Any:
    """``value`` with every string in it, at any depth, through :func:`~skinrender.terminal.printable`."""
    if isinstance(value, str):
        return printable(value)
    if isinstance(value, dict):
        return {key: escaped(item) for key, item in value.items()}
    if isinstance(value, list):
        return [escaped(item) for item in value]
    return value


def rest_bounds(asset: Asset) -> dict | None:
    """The box that holds the model in its rest pose (as the auto camera bounds it), or None when
    the scene has nothing to draw."""
    from skinrender import drawlist
    from skinrender.anim.timeline import Timeline
    from skinrender.posing import world_poses

    draw_list = drawlist.build_draw_list(asset)
    if not draw_list.items:
        return None
    world, weights, _ = world_poses(asset, Timeline(()), np.zeros(1))
    model = drawlist.build_bounds_model(asset, draw_list, weights)
    lo, hi = drawlist.frame_bounds(model, drawlist.frame_matrices(asset, draw_list, world))
    lo, hi = lo.min(axis=0), hi.max(axis=0)
    return {
        "min": [round(float(v), 6) for v in lo],
        "max": [round(float(v), 6) for v in hi],
        "size": [round(float(v), 6) for v in hi - lo],
    }
