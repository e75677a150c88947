"""Batch manifests: ``[defaults]`` plus ``[[job]]`` tables, expanded into one BatchJob per output.

::

    [defaults]
    size = "640x360"
    msaa = 0

    [[job]]
    model = "characters/*.glb"          # a path or a glob (one job per file, sorted)
    anim = "*"                          # every clip; or a name, '#2'; or timeline = "a@0, b@2+0.5"
                                        # or BVH files: "mocap/*.bvh" (one output per file)
    out = "renders/{model}-{anim}.mp4"  # {model}: file stem, {anim}: clip name, filesystem-safe

Any render option is a key, by its long name without dashes. Relative paths (model, out, a
timeline file, an environment, a role map) are relative to the manifest's folder. Everything is checked before anything is
rendered. Mistakes in the manifest itself (unknown key, bad value, a glob matching nothing, two
jobs writing one output) raise OptionError naming the job and the key. A problem that depends on
a model's contents (the file is corrupt, the clip is not in it, two clip names that give one file
name, a clip too long for ``max_frames``) fails only the jobs of that model: they are returned
with ``error`` set, reported, and the other jobs still run.

Outputs are untrusted paths: a placeholder's value (a model's stem, a clip name from the file) is
made a single safe path component (:func:`safe_name`: no ``.``/``..``, separators or control
characters, bounded length), placeholders take no conversion or format spec, and every output is
resolved (symlinks followed, ``%04d`` and ``####`` spelled one way) before outputs are compared
for duplicates and checked to lie inside the manifest's folder, the *output tree*. An output
outside it is refused unless ``allow_outside_outputs`` is set (``--allow-outside-outputs``).
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import re
import string
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from skinrender.asset import Asset
from skinrender.bvh import is_bvh
from skinrender.colour import parse_colour
from skinrender.errors import InputError, InputFileError, OptionError
from skinrender.inputs import read_regular, refusal
from skinrender.job import RenderJob
from skinrender.limits import Limits
from skinrender.loading import plan_model
from skinrender.options import RETARGET_MODES, canonical, merge_options, spans_text
from skinrender.output.lock import output_key
from skinrender.output.targets import parse_target
from skinrender.output.video import check_video
from skinrender.posing import job_timeline, timeline_length
from skinrender.timeline_spec import resolve_clip
from skinrender.timing import FrameList, plan_frames, sequence_length

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["BatchJob", "load_manifest", "parse_manifest", "safe_name"]

JOB_KEYS = ("model", "anim", "timeline")  # options the manifest expands itself (globs, anim = "*", paths)
BATCH_LEVEL = {"quiet": "--quiet", "report": "--report"}  # settings of `skinrender batch`, not of a job
ALL_CLIPS = "*"
PLACEHOLDERS = ("model", "anim")
DANCER_STEM = "dancer"
TIMELINE_FILE_SUFFIXES = (".toml", ".json")  # as skinrender.timeline_spec.timeline_from_option reads them
MAX_NAME = 100  # characters of a placeholder's value in a file name (NAME_MAX is 255 bytes)
MAX_DEPTH = 16  # nesting of tables and arrays in a manifest; real ones use 3


@dataclass(frozen=True)
class BatchJob:
    """One output of a batch.

    Attributes
    ----------
    source : str
        Where it came from, for messages: ``"jobs.toml: job[2] (chars/fox.glb)"``.
    model : str or None
        Absolute model path; None is the embedded dancer.
    anim : str or None
        The clip (``#index``) or timeline this job plays, as given to ``RenderJob.timeline``.
    render : RenderJob or None
        The full render (absolute paths); None when ``error`` is set and no output is known.
    frames : sequence of int
        The frame numbers this job renders (a range, or a FrameList for a list; empty when it failed).
    total : int
        Frames in the job's whole sequence (``--frame-range`` renders part of it).
    step : float
        Seconds between its frames (0 when it failed).
    error : str or None
        Why the job cannot run (its model failed to open, its clip is missing, ...).
    templated : bool
        Its output path comes from placeholders, so a clash with another job's is the model's
        doing (that job fails), not the manifest's (an OptionError).
    """

    source: str
    model: str | None
    anim: str | None
    render: RenderJob | None
    frames: Sequence[int] = range(0)
    total: int = 0
    error: str | None = None
    templated: bool = False
    step: float = 0.0

    @property
    def frame_count(self) -> int:
        return len(self.frames)

    @property
    def first(self) -> int:
        return self.frames[0]

    @property
    def last(self) -> int:
        return self.frames[-1]

    @property
    def output(self) -> str | None:
        return None if self.render is None else self.render.output.path


OpenModel = Callable[[str | None, Limits], Asset]


def load_manifest(
    path: str, *, open_model: OpenModel = plan_model, allow_outside_outputs: bool = False
) -> list[BatchJob]:
    """Read a ``.toml`` (or ``.json``) manifest and expand it; see :func:`parse_manifest`."""
    try:
        raw = read_regular(path, Limits(), shown=path, where="manifest size")
    except InputFileError as exc:
        raise InputError(f"{path}: cannot read the manifest: {exc.reason}") from exc
    try:
        if path.lower().endswith(".json"):
            data = json.loads(raw.decode("utf-8"))
        else:
            data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        kind = "JSON" if path.lower().endswith(".json") else "TOML"
        raise OptionError(f"{path}: not valid {kind}: {refusal(exc)}") from exc
    except RecursionError:
        raise OptionError(
            f"{path}: nested too deeply (a manifest nests tables and arrays at most {MAX_DEPTH} levels)"
        ) from None
    _check_depth(data, path)
    return parse_manifest(data, path, open_model=open_model, allow_outside_outputs=allow_outside_outputs)


def _check_depth(data: object, path: str) -> None:
    """Refuse nesting deeper than MAX_DEPTH (iteratively: a deep value must not recurse here either)."""
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        children = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
        for child in children:
            if isinstance(child, (dict, list)):
                if depth + 1 > MAX_DEPTH:
                    raise OptionError(
                        f"{path}: nested too deeply (a manifest nests tables and arrays at most {MAX_DEPTH} levels)"
                    )
                stack.append((child, depth + 1))


def parse_manifest(
    data: object, path: str, *, open_model: OpenModel = plan_model, allow_outside_outputs: bool = False
) -> list[BatchJob]:
    """Expand manifest ``data`` (as read from ``path``) into BatchJobs, in manifest order.

    Parameters
    ----------
    data : dict
        ``{"defaults": {...}, "job": [{...}, ...]}``.
    path : str
        The manifest file: relative paths are resolved against its folder; named in errors.
    open_model : callable
        ``open_model(path_or_None, limits) -> Asset``; by default the planning load
        (:func:`skinrender.loading.plan_model`: nodes, skins and clips, no geometry), so a model
        whose meshes are broken is refused when its job renders; tests pass a stand-in.
    allow_outside_outputs : bool
        Accept outputs outside the manifest's folder (symlinks resolved).

    Raises
    ------
    OptionError
        Anything wrong in the manifest itself, naming the job (``job[i]``) and key.
    """
    if not isinstance(data, dict) or not set(data) <= {"defaults", "job"}:
        found = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise OptionError(f"{path}: expected a [defaults] table and [[job]] tables, found {found}")
    defaults, tables = data.get("defaults", {}), data.get("job", [])
    if not isinstance(defaults, dict):
        raise OptionError(f"{path}: [defaults] must be a table")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise OptionError(f"{path}: needs at least one [[job]] table")
    folder = os.path.dirname(os.path.abspath(path))
    base = _canonical(defaults, f"{path}: [defaults]")
    models = _LastModel(open_model)
    jobs: list[BatchJob] = []
    for i, table in enumerate(tables):
        prefix = f"{path}: job[{i}]"
        where = f"{prefix} ({table.get('model', defaults.get('model', DANCER_STEM))})"
        values = _merge(base, _canonical(table, where))
        jobs += _expand(values, folder, prefix, models)
    if not allow_outside_outputs:
        _check_inside(jobs, folder)
    return _check_unique_outputs(jobs)


def safe_name(name: str) -> str:
    """A value usable as one file-name component.

    Runs of characters other than ``A-Za-z0-9._-`` (separators, control characters, spaces,
    non-ASCII) become ``_``; leading dots go, so it is never ``.``, ``..`` or a hidden name; a
    name longer than MAX_NAME is cut and tagged with a hash of the whole, so long names that
    share a start stay distinct. Never empty.
    """
    parts = re.sub(r"[^A-Za-z0-9._-]+", "_", name).split("_")
    cleaned = "_".join(part for part in parts if part.strip(".")).lstrip(".")  # "..", "." and hidden names go
    if len(cleaned) > MAX_NAME:
        digest = hashlib.sha256(name.encode("utf-8", "surrogateescape")).hexdigest()[:8]
        cleaned = f"{cleaned[: MAX_NAME - 9]}-{digest}"
    return cleaned or "_"


def _canonical(table: Mapping, where: str) -> dict[str, object]:
    out: dict[str, object] = {}
    for raw, value in table.items():
        name = raw.replace("-", "_")
        if name in BATCH_LEVEL:
            raise OptionError(
                f"{where}: key {raw!r} is a batch setting; pass {BATCH_LEVEL[name]} to `skinrender batch`"
            )
        try:
            name = canonical(raw)
        except OptionError as exc:
            raise OptionError(f"{where}: {exc.spelled('key')} (see `skinrender render --help`)") from None
        if name in JOB_KEYS and not isinstance(value, str):
            raise OptionError(f"{where}: key {raw!r}: expected a string, got {value!r}")
        out[name] = value
    return out


def _merge(base: dict, job: dict) -> dict[str, object]:
    merged = merge_options(
        {k: v for k, v in base.items() if k not in JOB_KEYS}, {k: v for k, v in job.items() if k not in JOB_KEYS}
    )
    clip_keys = ("anim", "timeline")
    chosen = job if any(k in job for k in clip_keys) else base
    merged.update({k: chosen[k] for k in clip_keys if k in chosen})
    if "model" in job or "model" in base:
        merged["model"] = job.get("model", base.get("model"))
    return merged


def _expand(values: dict, folder: str, prefix: str, models: _LastModel) -> list[BatchJob]:
    where = f"{prefix} ({values.get('model', DANCER_STEM)})"
    if "anim" in values and "timeline" in values:
        raise OptionError(f"{where}: keys 'anim' and 'timeline' exclude each other; give one")
    if "out" not in values:
        raise OptionError(f"{where}: missing key 'out' (the output file, pattern or folder)")
    out = values.pop("out")
    if not isinstance(out, str):
        raise OptionError(f"{where}: key 'out': expected a string, got {out!r}")
    _check_placeholders(out, where, has_anim="timeline" not in values)
    try:
        template = RenderJob.from_options({k: v for k, v in values.items() if k not in JOB_KEYS})
        parse_target(out, first_number=template.output.first_number)
    except OptionError as exc:
        raise OptionError(f"{where}: {exc.spelled('key')}") from None
    timeline = values.get("timeline")
    if isinstance(timeline, str) and timeline.lower().endswith(TIMELINE_FILE_SUFFIXES):
        timeline = os.path.join(folder, timeline)
    if template.retarget is not None and template.retarget not in RETARGET_MODES:  # a role map file
        template = replace(template, retarget=os.path.join(folder, os.path.expanduser(template.retarget)))
    if template.lighting.environment is not None:
        environment = os.path.join(folder, os.path.expanduser(template.lighting.environment))
        template = replace(template, lighting=replace(template.lighting, environment=environment))
    templated = any(name is not None for _, name, _, _ in string.Formatter().parse(out))
    anim = values.get("anim")
    motions = _file_paths(anim, folder, where, "anim") if isinstance(anim, str) and is_bvh(anim) else None
    jobs = []
    for model in _file_paths(values.get("model"), folder, where, "model"):
        stem = DANCER_STEM if model is None else _stem(model)
        label = f"{prefix} ({model or DANCER_STEM})"
        try:
            asset = models.get(model, template.limits)
            # A BVH file's one motion, named {anim} by the file's stem.
            specs = [(m, _stem(m)) for m in motions if m] if motions is not None else _clip_specs(asset, anim, timeline)
        except InputError as exc:
            jobs.append(BatchJob(label, model, values.get("anim") or timeline, None, error=str(exc)))
            continue
        for spec, shown in specs:
            path = os.path.join(folder, out.format(model=safe_name(stem), anim=safe_name(shown or "")))
            render = replace(template, model=model, timeline=spec, output=replace(template.output, path=path))
            jobs.append(_planned(label, asset, render, shown, templated=templated))
    return jobs


def _planned(label: str, asset, render: RenderJob, shown: str | None, templated: bool) -> BatchJob:
    """The job with its frame range, or with ``error`` when the model cannot play it."""
    try:
        timeline = job_timeline(asset, render)
        length = sequence_length(render.time, render.camera, timeline_length(asset, timeline))
        plan = plan_frames(render.time, length, max_frames=render.limits.max_frames)
        target = parse_target(render.output.path, frame_count=plan.total, first_number=render.output.first_number)
        if target.kind == "video":
            alpha = parse_colour(render.image.background)[3] < 1.0
            check_video(target.format, render.output, width=render.image.width, height=render.image.height, alpha=alpha)
    except InputError as exc:
        error = exc.spelled("key") if isinstance(exc, OptionError) else str(exc)
        return BatchJob(label, render.model, shown, render, error=error, templated=templated)
    if isinstance(plan.indices, FrameList) and target.kind == "video":
        return BatchJob(
            label,
            render.model,
            shown,
            render,
            error=f"{render.output.path}: a video needs one run of "
            f"consecutive frames, not frame_range {spans_text(render.time.frame_range or ())}",
            templated=templated,
        )
    return BatchJob(label, render.model, shown, render, plan.indices, plan.total, templated=templated, step=plan.step)


def _check_placeholders(out: str, where: str, has_anim: bool) -> None:
    try:
        list(string.Formatter().parse(out))
    except ValueError as exc:
        raise OptionError(f"{where}: key 'out' {out!r}: {exc} (write {{{{ and }}}} for literal braces)") from None
    for _, name, spec, conversion in string.Formatter().parse(out):
        if name is None:
            continue
        if spec or conversion:
            given = f"{{{name}{'!' + conversion if conversion else ''}{':' + spec if spec else ''}}}"
            raise OptionError(
                f"{where}: key 'out' {out!r}: {given}: placeholders take no conversion or format spec; write {{{name}}}"
            )
        if name not in PLACEHOLDERS:
            raise OptionError(
                f"{where}: key 'out' {out!r}: unknown placeholder {{{name}}}; "
                f"use {', '.join('{' + p + '}' for p in PLACEHOLDERS)}"
            )
        if name == "anim" and not has_anim:
            raise OptionError(f"{where}: key 'out' {out!r}: {{anim}} names a clip, but this job plays a timeline")


def _file_paths(given: str | None, folder: str, where: str, key: str) -> Sequence[str | None]:
    """The files a ``model`` (or BVH ``anim``) key names: a path or a glob, relative to ``folder``."""
    if given is None:
        return [None]
    pattern = os.path.join(folder, os.path.expanduser(given))
    if glob.has_magic(given):
        found = sorted(p for p in glob.glob(pattern) if os.path.isfile(p))
        if not found:
            raise OptionError(f"{where}: key {key!r}: {given!r} matches no files (in {folder})")
        return found
    if not os.path.isfile(pattern):
        raise OptionError(f"{where}: key {key!r}: file {pattern} not found")
    return [pattern]


def _stem(path: str) -> str:
    return os.path.splitext(os.path.basename(path))[0]


def _clip_specs(asset, anim: str | None, timeline: str | None) -> list[tuple[str | None, str | None]]:
    """(RenderJob.timeline, what it plays: the clip name or the timeline) per output of one model.

    Clips are passed on as ``#index``: a clip name may contain ``@`` or ``,``, which a timeline
    spec would read as syntax.
    """
    if timeline is not None:
        return [(timeline, timeline)]
    if anim == ALL_CLIPS:
        if not asset.clips:
            raise OptionError(f'{asset.path}: has no animations, so anim = "*" selects nothing')
        return [(f"#{c.index}", c.name) for c in asset.clips]
    if anim is None:
        return [(None, asset.clips[0].name if asset.clips else None)]
    clip = resolve_clip(asset.clips, anim, asset.path)
    return [(f"#{clip.index}", clip.name)]


def resolved_output(job: BatchJob) -> str:
    """The output of ``job`` as it will be on disk: its folder with symlinks resolved, its file
    name with a frame pattern spelled one way (``%04d``), so two spellings of one output compare equal."""
    if job.render is None:
        raise ValueError(f"{job.source}: a job without a render has no output")
    target = parse_target(job.render.output.path, frame_count=job.total or None)
    return os.path.normcase(os.path.join(os.path.realpath(target.folder), output_key(target)))


def _check_inside(jobs: list[BatchJob], folder: str) -> None:
    tree = os.path.realpath(folder)
    for job in jobs:
        if job.render is None or job.error is not None:
            continue
        resolved = resolved_output(job)
        if os.path.commonpath([tree, resolved]) != tree:
            raise OptionError(
                f"{job.source}: key 'out': {job.render.output.path} resolves to {resolved}, outside the manifest's "
                f"folder {tree}; outputs stay inside it unless the batch runs with --allow-outside-outputs"
            )


def _check_unique_outputs(jobs: list[BatchJob]) -> list[BatchJob]:
    """Refuse two jobs writing one output; when placeholders made the clash (a model's clip names
    that give one file name), only the later job fails."""
    seen: dict[str, BatchJob] = {}
    out = []
    for job in jobs:
        if job.render is None or job.error is not None:
            out.append(job)
            continue
        key = resolved_output(job)
        first = seen.get(key)
        if first is None:
            seen[key] = job
            out.append(job)
            continue
        message = (
            f"{job.source}: key 'out': {job.render.output.path} is also written by {first.source}"
            + (
                f" (clips {first.anim!r} and {job.anim!r} give one file name)"
                if first.anim != job.anim and job.templated
                else ""
            )
            + "; give each job its own output (use {model} and {anim})"
        )
        if not job.templated:
            raise OptionError(message)
        out.append(replace(job, error=message))
    return out


class _LastModel:
    """Opens each model once while its jobs expand (a glob's jobs come one model at a time)."""

    def __init__(self, open_model: OpenModel) -> None:
        self._open = open_model
        self._key: tuple | None = None
        self._value: object = None

    def get(self, path: str | None, limits) -> object:
        if self._key != (path, limits):
            self._key = (path, limits)
            try:
                self._value = self._open(path, limits)
            except InputError as exc:
                self._value = exc
        if isinstance(self._value, InputError):
            raise self._value
        return self._value
