"""Timelines from text and files (DESIGN.md sections 4 and 4b), resolved against one model.

Shorthand (``--anim``, ``--timeline``)::

    hip-hop@0, rumba@3+0.5, moves/wave.glb:Wave@6+1     [FILE.glb:]NAME[@START[+BLEND]]; NAME or #INDEX
    walk.bvh@0, run.bvh:0@3+0.5                         FILE.bvh[:0][@START[+BLEND]]: its one motion

Entries are split on ',' and each entry on its last '@', so clip names may contain spaces, '-',
':', '|', '.' or '@' (but not ','; use a file for those). A prefix ending in ``.glb:``, ``.gltf:``
or ``.bvh:`` names another file whose clip is played on this model, matched by node name; a
relative path there is relative to the current folder. A BVH file holds one clip: ``walk.bvh``,
``walk.bvh:0`` (and in files, ``file = "walk.bvh"`` without ``anim``) name it. A whole ``--anim``
value ending in ``.bvh`` is that file alone, whatever characters its path holds.

A clip of another rig is retargeted (DESIGN 4c; ``skinrender.anim.retarget``) rather than matched
by name: ``retarget`` (``--retarget``, or the entry key) is ``auto`` (retarget a BVH clip, and a
glTF clip when the two rigs' shared joints rest in other orientations or they share none),
``names`` or a ``.toml`` role map.

A file (``.toml`` or ``.json``) has ``[[clip]]`` tables (the base layer), optional ``[[layer]]``
tables, each with its own ``[[layer.clip]]`` tables, an optional ``root_motion`` and an optional
``root_joint`` (the skin joint in-place holds). Entry keys: ``anim`` (required), ``start``
(default 0, as in the shorthand), ``blend``, ``ease``, ``clock``, ``speed``, ``from``, ``to``,
``loop``, ``file`` (relative to the timeline file's folder), ``retarget`` (a map file relative to
it too), ``source_up`` (the clip's rig's up axis), and in additive layers ``reference``.
Layer keys: ``name``, ``mode``, ``weight``, ``mask``, ``exclude``, ``clip``, ``retarget`` (its
entries' default).

This module reads files and names; the evaluation is ``skinrender.anim`` (pure numpy).
"""

from __future__ import annotations

import difflib
import json
import os
import re
import sys
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from skinrender.anim.entries import CLOCKS, EASES, LOOPS, TimelineEntry
from skinrender.anim.hierarchy import subtree_mask
from skinrender.anim.layers import MODES, Layer
from skinrender.anim.retarget import REST_TOLERANCE_DEGREES, retarget_clip, same_rig
from skinrender.anim.rootmotion import skin_joint_named
from skinrender.anim.timeline import Timeline
from skinrender.asset import Asset, Channel, Clip
from skinrender.bvh import is_bvh
from skinrender.bvh.up import motion_direction, rest_direction, up_rotation
from skinrender.errors import AnimationNotFoundError, InputFileError, TimelineError
from skinrender.inputs import open_regular, refusal
from skinrender.limits import Limits
from skinrender.loading import load_clip_source
from skinrender.options import RETARGET_MODES, ROOT_MOTIONS, SOURCE_UPS, retarget
from skinrender.rolemap import check_map_joints, is_humanoid, read_role_map, require_roles, rig_roles

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["load_timeline_file", "parse_timeline", "resolve_clip", "split_file_prefix", "timeline_from_option"]

# Ranges of entry values: beyond them (t - start) / blend or speed * t overflow or lose every digit.
MAX_SECONDS = 1e9
MIN_BLEND = 1e-6
MIN_SPEED, MAX_SPEED = 1e-6, 1e6
ENTRY_KEYS = ("anim", "start", "blend", "ease", "clock", "speed", "from", "to", "loop", "file", "retarget", "source_up")
LAYER_ENTRY_KEYS = ENTRY_KEYS + ("reference",)
LAYER_KEYS = ("name", "mode", "weight", "mask", "exclude", "clip", "retarget")
TOP_KEYS = ("clip", "layer", "root_motion", "root_joint")
MAX_NESTING = 8  # containers deep; a real timeline file needs 5 (root, layer list, layer, clip list, clip)
MAX_FILE_BYTES = 4 * 1024**2
GRAMMAR = (
    'Timeline grammar: [FILE.glb:]NAME[@START[+BLEND]], ... in seconds, e.g. "hip-hop@0, rumba@3+0.5, flair@6+1";\n'
    "  FILE.bvh[:0] plays a BVH file's motion.\n"
    "  NAME is a clip name or #INDEX, START (default 0) must not decrease, BLEND >= 0 (default 0: a cut).\n"
    "  Files (.toml/.json): [[clip]] tables with keys anim, start (default 0), blend, ease (linear|smoothstep),\n"
    "  clock (global|restart), speed (1e-6 to 1e6), from, to (clip seconds), loop (repeat|once|pingpong), file,\n"
    "  retarget (auto|names|MAP.toml), source_up (+x|-x|+y|-y|+z|-z);\n"
    "  [[layer]] tables with name, mode (override|additive), weight (0..1), mask, exclude (joint names)\n"
    "  and [[layer.clip]] entries (plus reference, additive only); root_motion = keep|in-place;\n"
    "  root_joint = a skin joint's name (what in-place holds; default: the hips)."
)
_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_WHEN = re.compile(rf"\s*(?P<start>{_NUMBER})\s*(?:\+\s*(?P<blend>{_NUMBER})\s*)?")
_FILE_PREFIX = re.compile(r"(?P<file>.+?\.(?:glb|gltf|bvh)):(?P<name>.+)", re.IGNORECASE | re.DOTALL)
BVH_CLIP_NAMES = ("", "0", "#0")  # besides the file's stem: how an entry names a BVH file's one clip


def _fail(entry: str, problem: str) -> TimelineError:
    return TimelineError(f"timeline entry {entry!r}: {problem}\n{GRAMMAR}")


def resolve_clip(clips: Sequence[Clip], name_or_index: str, path: str) -> Clip:
    """Find a clip by exact name, or by index written ``#2``.

    Raises AnimationNotFoundError (listing the clips, suggesting the closest name) when nothing
    matches, and TimelineError when the name belongs to several clips.
    """
    named = [c for c in clips if c.name == name_or_index]
    if len(named) > 1:
        which = ", ".join(f"#{c.index}" for c in named)
        raise TimelineError(
            f"animation name {name_or_index!r} is shared by clips {which} in {path}; "
            f"select one by index, e.g. --anim '#{named[0].index}'"
        )
    if named:
        return named[0]
    by_index = re.fullmatch(r"#(\d+)", name_or_index.strip())
    if by_index and int(by_index.group(1)) < len(clips):
        return clips[int(by_index.group(1))]
    raise AnimationNotFoundError(name_or_index, path, [(c.index, c.name, c.duration) for c in clips])


def split_file_prefix(name: str, clips: Sequence[Clip]) -> tuple[str | None, str]:
    """``"moves/wave.glb:Wave"`` -> ``("moves/wave.glb", "Wave")``, ``"walk.bvh"`` ->
    ``("walk.bvh", "0")``; a clip of this model named exactly ``name`` wins over the prefix reading."""
    if any(c.name == name for c in clips):
        return None, name
    if is_bvh(name):
        return name, "0"
    match = _FILE_PREFIX.fullmatch(name)
    if match is None:
        return None, name
    return match["file"], match["name"]


class _Resolver:
    """Builds the clip table: the model's clips, then other files' clips remapped by node name or
    retargeted. ``retarget`` is the default for entries that give none (a map path relative to
    the current folder)."""

    def __init__(
        self, asset: Asset, limits: Limits | None, retarget: str = "auto", source_up: str | None = None
    ) -> None:
        self.asset = asset
        self.limits = limits
        self.retarget = retarget
        self.source_up = source_up
        self.table: list[Clip] = list(asset.clips)
        self.loaded: dict[str, Asset] = {}
        self.remapped: dict[tuple[str, int, str, str | None], int] = {}
        self.maps: dict[str, dict[str, str]] = {}
        self.warnings: list[str] = []

    @cached_property
    def node_of(self) -> dict[str, int]:
        """Sorted node index by name (the first node of a duplicated name)."""
        found: dict[str, int] = {}
        for i, name in enumerate(self.asset.nodes.names):
            found.setdefault(name, i)
        return found

    def clip(self, anim: str, file: str | None, folder: str, mode: str | None = None, up: str | None = None) -> int:
        """The table index of clip ``anim`` (of ``file``, else of the model); ``mode`` is the
        entry's ``retarget`` (a map path relative to ``folder``) and ``up`` its ``source_up``,
        None for the defaults."""
        if file is None:
            return resolve_clip(self.asset.clips, anim, self.asset.path).index
        path = os.path.normpath(os.path.join(folder, file))
        if path not in self.loaded:
            self.loaded[path] = load_clip_source(path, limits=self.limits)
        other = self.loaded[path]
        clip = _bvh_clip(other, anim, path) if is_bvh(path) else resolve_clip(other.clips, anim, path)
        if mode is None:
            mode = self.retarget
        elif mode not in RETARGET_MODES:
            mode = os.path.normpath(os.path.join(folder, mode))
        up = self.source_up if up is None else up
        key = (path, clip.index, mode, up)
        if key not in self.remapped:
            self.remapped[key] = len(self.table)
            self.table.append(self._made(clip, other, path, file, mode, up))
        return self.remapped[key]

    def _made(self, clip: Clip, other: Asset, path: str, file: str, mode: str, up: str | None) -> Clip:
        """``clip`` of another file for this model: matched by name (``names``; ``auto`` for a
        glTF clip of the same rig, or where either rig is not humanoid) or retargeted by humanoid
        roles (``auto`` retargets a BVH clip between humanoids always); ``up`` is the source's up
        axis (None: +Y for glTF, found for BVH)."""
        bvh = is_bvh(path)
        if mode == "names" or (mode == "auto" and not bvh and same_rig(other.nodes, self.asset.nodes)):
            return self._remap(clip, other, path, file)
        given: dict[str, str] = {}
        if mode != "auto":
            if mode not in self.maps:
                self.maps[mode] = read_role_map(mode, self.limits if self.limits is not None else Limits())
                check_map_joints(mode, self.maps[mode], ((path, other.nodes), (self.asset.path, self.asset.nodes)))
            given = self.maps[mode]
        source = rig_roles(other.nodes, other.skins, given)
        target = rig_roles(self.asset.nodes, self.asset.skins, given)
        if mode == "auto" and not (is_humanoid(source) and is_humanoid(target)):
            return self._remap(clip, other, path, file)
        what = f"animation {clip.name!r} of {path}"
        require_roles(source, path, what)
        require_roles(target, self.asset.path, what)
        try:
            # glTF is +Y up; a BVH file's rest and motion are each stood on +Y (DESIGN 4c, Up).
            hips, head = source["hips"], source["head"]
            up_rest = up_motion = None
            if up is not None:
                up_rest = up_motion = up_rotation(np.eye(3)["xyz".index(up[1])] * (1.0 if up[0] == "+" else -1.0))
            elif bvh:
                up_rest = up_rotation(rest_direction(other.nodes, hips, head))
                up_motion = up_rotation(motion_direction(other, clip, hips, head))
            return retarget_clip(
                clip,
                other.nodes,
                self.asset.nodes,
                source,
                target,
                index=len(self.table),
                name=f"{file}:{clip.name}",
                up_rest=up_rest,
                up_motion=up_motion,
            )
        except ValueError as exc:
            raise TimelineError(f"{path}: cannot retarget {what} onto {self.asset.path}: {exc}") from None

    def _remap(self, clip: Clip, other: Asset, path: str, file: str) -> Clip:
        """The one place a clip of another file (glTF or BVH) is applied to this model: today by
        node name (DESIGN 4b)."""
        nodes = self.asset.nodes
        kept: list[Channel] = []
        sources: list[int] = []  # the node each kept channel animates in the other file
        dropped: list[str] = []
        for c in clip.channels:
            name = other.nodes.names[c.node]
            target = self.node_of.get(name)
            width = int(other.nodes.weight_count[c.node])
            if target is None or (c.path == "weights" and width != int(nodes.weight_count[target])):
                dropped.append(f"{name}.{c.path}")
                continue
            kept.append(Channel(target, c.path, c.interpolation, c.times, c.values))
            sources.append(c.node)
        if not kept:
            raise TimelineError(
                f"{path}: animation {clip.name!r} animates no node of {self.asset.path} "
                f"(its channels target {', '.join(dropped[:8])}{' ...' if len(dropped) > 8 else ''}); "
                "clips from other files are matched by node name"
            )
        self._check_rest(clip, other, path, kept, sources)
        if dropped:
            self.warnings.append(
                f"{path}: animation {clip.name!r}: {len(dropped)} channel(s) target nodes "
                f"{self.asset.path} does not have (or with another morph-target count), "
                f"dropped: {', '.join(dropped)}"
            )
        return Clip(len(self.table), f"{file}:{clip.name}", tuple(kept), clip.duration)

    def _check_rest(self, clip: Clip, other: Asset, path: str, kept: list[Channel], sources: list[int]) -> None:
        """Warn when matched joints rest in other orientations: matching by name does not retarget."""
        mine = [c.node for c in kept]
        limit = np.cos(np.radians(REST_TOLERANCE_DEGREES))
        rotation = np.einsum("ij,ij->i", self.asset.nodes.rotation[mine], other.nodes.rotation[sources])
        turned = np.abs(rotation) < np.cos(np.radians(REST_TOLERANCE_DEGREES) / 2)  # q.q' = cos(angle / 2)
        # A bone's offset from its parent pointing another way (the exporters' bone axes differ).
        a, b = self.asset.nodes.translation[mine], other.nodes.translation[sources]
        lengths = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            turned |= (lengths > 0.0) & (np.einsum("ij,ij->i", a, b) < limit * lengths)
        if turned.any():
            names = sorted({self.asset.nodes.names[c.node] for c, t in zip(kept, turned) if t})
            self.warnings.append(
                f"{path}: animation {clip.name!r}: {len(names)} joint(s) rest in another "
                f"orientation than in {self.asset.path} ({', '.join(names[:5])}"
                f"{' ...' if len(names) > 5 else ''}); the clip is applied as it is, not "
                "retargeted, so it will not look as it does on its own rig (--retarget auto retargets humanoid rigs)"
            )

    def nodes_named(self, name: object, where: str) -> list[int]:
        """Every node called ``name`` (exporters such as FBX2glTF repeat a bone's name on its mesh node)."""
        if not isinstance(name, str):
            raise TimelineError(f"{where}: joint names must be strings, got {name!r}")
        names = self.asset.nodes.names
        found = [i for i, n in enumerate(names) if n == name]
        if found:
            return found
        ending = [n for n in dict.fromkeys(names) if n.lower().endswith(name.lower())][:3]
        close = ending + [n for n in difflib.get_close_matches(name, names, n=3, cutoff=0.6) if n not in ending]
        hint = f" Did you mean {', '.join(map(repr, close[:3]))}?" if close else ""
        raise TimelineError(
            f"{where}: no node named {name!r} in {self.asset.path}.{hint} "
            "`skinrender info` lists each clip's animated joints"
        )

    def subtrees(self, names: list, where: str) -> np.ndarray:
        """(N,) bool: the nodes named and all their descendants."""
        roots = [i for name in names for i in self.nodes_named(name, where)]
        return subtree_mask(self.asset.nodes, np.array(roots, dtype=np.int64))


def _bvh_clip(other: Asset, anim: str, path: str) -> Clip:
    """A BVH file's one clip, named ``""``, ``0``, ``#0`` or by the file's stem."""
    if not other.clips:
        raise TimelineError(f"{path}: has no motion (Frames: 0), so it cannot be played")
    clip = other.clips[0]
    if anim.strip() not in BVH_CLIP_NAMES + (clip.name,):
        raise TimelineError(f"{path}: a BVH file holds one motion, so name it {path} or {path}:0 (got {anim!r})")
    return clip


def _check_entries(
    labelled: list[tuple[str, TimelineEntry]], table: Sequence[Clip], defaulted: Sequence[bool]
) -> tuple[TimelineEntry, ...]:
    """The entries, checked; ``defaulted[i]``: entry i gave no start (it starts at 0)."""
    previous = -np.inf
    for (label, entry), unstarted in zip(labelled, defaulted):
        for key in ("start", "blend", "speed", "clip_from"):
            if not np.isfinite(getattr(entry, key)):
                raise _fail(label, f"{key.replace('clip_', '')} must be a finite number, got {getattr(entry, key)}")
        if abs(entry.start) > MAX_SECONDS:
            raise _fail(label, f"start must be within +-{MAX_SECONDS:g} seconds, got {entry.start:g}")
        if entry.blend < 0.0 or 0.0 < entry.blend < MIN_BLEND or entry.blend > MAX_SECONDS:
            raise _fail(
                label, f"blend must be 0 (a cut) or {MIN_BLEND:g} to {MAX_SECONDS:g} seconds, got {entry.blend:g}"
            )
        if not MIN_SPEED <= entry.speed <= MAX_SPEED:
            raise _fail(label, f"speed must be between {MIN_SPEED:g} and {MAX_SPEED:g}, got {entry.speed:g}")
        for key, allowed in (("ease", EASES), ("clock", CLOCKS), ("loop", LOOPS)):
            if getattr(entry, key) not in allowed:
                raise _fail(label, f"{key} must be one of {', '.join(allowed)}, got {getattr(entry, key)!r}")
        clip = table[entry.clip]
        end = clip.duration if entry.clip_to is None else entry.clip_to
        if not (0.0 <= entry.clip_from <= end <= clip.duration) or not np.isfinite(end):
            raise _fail(
                label,
                f"from = {entry.clip_from} and to = {end} must satisfy 0 <= from <= to <= "
                f"{clip.duration:g} (the clip's duration in seconds)",
            )
        if entry.reference is not None and not 0.0 <= entry.reference <= clip.duration:
            raise _fail(label, f"reference = {entry.reference} is outside the clip (0 to {clip.duration:g} s)")
        given = " (no start given: 0 by default)" if unstarted else ""
        if entry.start < previous:
            raise _fail(
                label,
                f"starts at {entry.start} s{given}, before the previous entry ({previous} s); "
                "entries must be listed in order of start time",
            )
        if unstarted and entry.start == previous and entry.blend == 0.0:
            # Without a blend it would replace the previous entry from 0 on: that one never plays.
            raise _fail(
                label,
                f"starts at 0 s{given}, with the previous entry, which then never plays; "
                "give each later entry its start (or a blend from the previous one)",
            )
        previous = entry.start
    return tuple(entry for _, entry in labelled)


def parse_timeline(
    spec: str,
    asset: Asset,
    *,
    limits: Limits | None = None,
    folder: str = ".",
    retarget: str = "auto",
    source_up: str | None = None,
) -> Timeline:
    """Parse the shorthand ``"hip-hop@0, rumba@3+0.5, flair@6+1"`` (a single NAME is ``NAME@0``).

    ``folder`` is where relative ``FILE.glb:`` prefixes are found; ``limits`` bound loading them;
    ``retarget`` says how their clips play (auto, names or a role map file), ``source_up`` the up
    axis of their rigs (None: +Y for glTF, found for BVH).
    """
    if not spec.strip():
        raise TimelineError(f"empty timeline\n{GRAMMAR}")
    names = {c.name for c in asset.clips}
    resolver = _Resolver(asset, limits, retarget, source_up)
    labelled, defaulted = [], []
    for raw in spec.split(","):
        text = raw.strip()
        if not text:
            raise _fail(spec, "has an empty entry (two commas, or a trailing comma)")
        name, at, when = text.rpartition("@")
        match = _WHEN.fullmatch(when) if at else None
        if match is None:
            if at and text not in names and split_file_prefix(text, asset.clips)[0] is None:
                raise _fail(text, f"{when!r} is not START or START+BLEND (seconds)")
            name, start, blend = text, 0.0, 0.0
            defaulted.append(True)
        else:
            defaulted.append(False)
            start, blend = float(match["start"]), float(match["blend"] or 0.0)
        name = name.strip()
        if not name:
            raise _fail(text, "missing the clip name before '@'")
        file, anim = split_file_prefix(name, asset.clips)
        clip = resolver.clip(anim, file, folder)
        labelled.append((text, TimelineEntry(clip=clip, start=start, blend=blend)))
    entries = _check_entries(labelled, resolver.table, defaulted)
    return Timeline(entries, clips=tuple(resolver.table), warnings=tuple(resolver.warnings))


def _number(label: str, table: dict, key: str, default: float | None) -> float:
    value = table.get(key, default)
    if value is None:
        raise _fail(label, f"missing required key {key!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(label, f"{key} must be a number, got {value!r}")
    return float(value)


def _optional_number(label: str, table: dict, key: str) -> float | None:
    return _number(label, table, key, None) if key in table else None


def _nesting(data: Any) -> int:
    """How many containers deep ``data`` goes, counted without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            deepest = max(deepest, depth)
            if depth > MAX_NESTING:
                return depth
            stack += [(v, depth + 1) for v in (value.values() if isinstance(value, dict) else value)]
    return deepest


def _read(path: str) -> dict:
    suffix = Path(path).suffix.lower()
    if suffix not in (".toml", ".json"):
        raise TimelineError(f"{path}: a timeline file must end in .toml or .json\n{GRAMMAR}")
    try:
        with open_regular(path) as f:
            raw = f.read(MAX_FILE_BYTES + 1)
        text = raw.decode("utf-8")
    except InputFileError as exc:
        raise TimelineError(f"{path}: cannot read the timeline file: {exc.reason}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise TimelineError(f"{path}: cannot read the timeline file: {exc}") from exc
    if len(raw) > MAX_FILE_BYTES:
        raise TimelineError(f"{path}: a timeline file may hold at most {MAX_FILE_BYTES} bytes")
    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except ValueError as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors, as is a number too long
        raise TimelineError(f"{path}: not valid {suffix[1:].upper()}: {refusal(exc)}\n{GRAMMAR}") from exc
    except RecursionError:
        raise TimelineError(
            f"{path}: nested too deeply (a timeline file is at most {MAX_NESTING} tables or arrays deep)"
        ) from None
    if _nesting(data) > MAX_NESTING:
        raise TimelineError(
            f"{path}: nested too deeply (a timeline file is at most {MAX_NESTING} tables or arrays deep)"
        )
    if not isinstance(data, dict) or "clip" not in data or set(data) - set(TOP_KEYS):
        found = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise TimelineError(
            f"{path}: expected a list of 'clip' tables, optional 'layer' tables, "
            f"'root_motion' and 'root_joint', found {found}\n{GRAMMAR}"
        )
    return data


def _tables(value: object, where: str) -> list[dict]:
    if not isinstance(value, list) or not value or not all(isinstance(t, dict) for t in value):
        raise TimelineError(f"{where} must be a non-empty list of tables\n{GRAMMAR}")
    return value


def _entries(
    tables: list[dict], where: str, keys: Sequence[str], resolver: _Resolver, folder: str, mode: object = None
) -> tuple[TimelineEntry, ...]:
    """The entries of ``tables``; ``mode`` is their layer's ``retarget`` (None: the default)."""
    labelled = []
    for i, table in enumerate(tables):
        label = f"{where}[{i}] {json.dumps(table, default=str)}"
        unknown = sorted(set(table) - set(keys))
        if unknown:
            raise _fail(label, f"unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(keys)}")
        file = table.get("file")
        anim = table.get("anim", "0" if isinstance(file, str) and is_bvh(file) else None)
        if not isinstance(anim, str):
            raise _fail(label, f"'anim' must be a clip name or '#INDEX' string, got {anim!r}")
        if file is not None and not isinstance(file, str):
            raise _fail(label, f"'file' must be a path string, got {file!r}")
        given = table.get("retarget", mode)
        if given is not None:
            try:
                given = retarget(given)
            except ValueError as exc:
                raise _fail(label, f"retarget: {exc}, got {given!r}") from None
        up = table.get("source_up")
        if up is not None and up not in SOURCE_UPS:
            raise _fail(label, f"source_up must be one of {', '.join(SOURCE_UPS)}, got {up!r}")
        entry = TimelineEntry(
            clip=resolver.clip(anim, file, folder, given, up),
            start=_number(label, table, "start", 0.0),
            blend=_number(label, table, "blend", 0.0),
            ease=table.get("ease", "linear"),
            clock=table.get("clock", "global"),
            speed=_number(label, table, "speed", 1.0),
            clip_from=_number(label, table, "from", 0.0),
            clip_to=_optional_number(label, table, "to"),
            loop=table.get("loop", "repeat"),
            reference=_optional_number(label, table, "reference"),
        )
        labelled.append((label, entry))
    return _check_entries(labelled, resolver.table, ["start" not in t for t in tables])


def _names(value: object, where: str) -> list:
    if not isinstance(value, list):
        raise TimelineError(f"{where} must be a list of joint names, got {value!r}")
    return value


def _layer(table: dict, where: str, resolver: _Resolver, folder: str) -> Layer:
    unknown = sorted(set(table) - set(LAYER_KEYS))
    if unknown:
        raise TimelineError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(LAYER_KEYS)}"
        )
    name = table.get("name", where.rsplit(": ", 1)[-1])
    mode = table.get("mode", "override")
    if mode not in MODES:
        raise TimelineError(f"{where}: mode must be one of {', '.join(MODES)}, got {mode!r}")
    weight = table.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not 0.0 <= weight <= 1.0:
        raise TimelineError(f"{where}: weight must be a number from 0 to 1, got {weight!r}")
    nodes = resolver.asset.nodes
    mask_names = _names(table.get("mask", []), f"{where}.mask")
    exclude_names = _names(table.get("exclude", []), f"{where}.exclude")
    inside = resolver.subtrees(mask_names, f"{where}.mask") if mask_names else np.ones(nodes.count, dtype=bool)
    inside &= ~resolver.subtrees(exclude_names, f"{where}.exclude")
    tables = _tables(table.get("clip"), f"{where}.clip")
    keys = LAYER_ENTRY_KEYS if mode == "additive" else ENTRY_KEYS
    entries = _entries(tables, f"{where}.clip", keys, resolver, folder, table.get("retarget"))
    return Layer(entries, inside.astype(np.float64), mode, float(weight), str(name))


def load_timeline_file(
    path: str, asset: Asset, *, limits: Limits | None = None, retarget: str = "auto", source_up: str | None = None
) -> Timeline:
    """Read a ``.toml`` or ``.json`` timeline (see the module docstring) for ``asset``.

    Relative ``file`` keys are relative to the timeline file's folder; ``limits`` bound loading them;
    ``retarget`` and ``source_up`` are the defaults of entries that give none (a map path as given).
    """
    data = _read(path)
    folder = os.path.dirname(path) or "."
    resolver = _Resolver(asset, limits, retarget, source_up)
    entries = _entries(_tables(data["clip"], f"{path}: 'clip'"), f"{path}: clip", ENTRY_KEYS, resolver, folder)
    layers = data.get("layer", [])
    if "layer" in data:
        layers = _tables(layers, f"{path}: 'layer'")
    stack = tuple(_layer(t, f"{path}: layer[{i}]", resolver, folder) for i, t in enumerate(layers))
    root_motion = data.get("root_motion", "keep")
    if root_motion not in ROOT_MOTIONS:
        raise TimelineError(f"{path}: root_motion must be one of {', '.join(ROOT_MOTIONS)}, got {root_motion!r}")
    joint = data.get("root_joint")
    if joint is not None and not isinstance(joint, str):
        raise TimelineError(f"{path}: root_joint must be a joint's name (a string), got {joint!r}")
    try:
        held = None if joint is None else skin_joint_named(asset.nodes, asset.skins, joint)
    except ValueError as exc:
        raise TimelineError(f"{path}: root_joint: {exc}") from None
    return Timeline(entries, stack, tuple(resolver.table), root_motion, tuple(resolver.warnings), held)


def timeline_from_option(
    value: str, asset: Asset, *, limits: Limits | None = None, retarget: str = "auto", source_up: str | None = None
) -> Timeline:
    """``--anim``/``--timeline`` value: a ``.toml``/``.json`` file path, a ``.bvh`` file's motion
    (the whole value is the path), else the shorthand; ``retarget`` is ``--retarget`` (auto, names
    or a role map path) and ``source_up`` ``--source-up``."""
    if Path(value).suffix.lower() in (".toml", ".json"):
        return load_timeline_file(value, asset, limits=limits, retarget=retarget, source_up=source_up)
    if is_bvh(value) and not any(c.name == value for c in asset.clips):
        resolver = _Resolver(asset, limits, retarget, source_up)
        entry = TimelineEntry(clip=resolver.clip("0", value, "."), start=0.0, blend=0.0)
        return Timeline((entry,), clips=tuple(resolver.table), warnings=tuple(resolver.warnings))
    return parse_timeline(value, asset, limits=limits, retarget=retarget, source_up=source_up)
