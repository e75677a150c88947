"""run(job): frame times -> poses -> draw inputs -> render -> write, overlapped.

Poses are computed in vectorised chunks of frames. The renderer renders frame k+1 while frame k is
read back, and the writer encodes in its own threads (or ffmpeg's process), so memory stays
bounded by the chunk size and the queues, whatever the frame count.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from skinrender import __version__, drawlist
from skinrender.anim.entries import entry_timing
from skinrender.anim.timeline import Timeline
from skinrender.asset import Asset
from skinrender.camera import Camera, marked_frame, place_camera, turntable_turns
from skinrender.colour import parse_colour
from skinrender.errors import Interrupted, OptionError, SkinrenderError
from skinrender.facing import front_vector
from skinrender.job import RenderJob
from skinrender.limits import chunk_frames
from skinrender.loading import load_model, model_label
from skinrender.options import spans_text
from skinrender.output import FrameWriter, alpha_warning, open_writer
from skinrender.output.exr import camera_header
from skinrender.output.targets import Target, parse_target, plan_outputs
from skinrender.output.video import check_video, fps_fraction
from skinrender.posing import held_joint, job_timeline, timeline_length, world_poses
from skinrender.renderer.film import FilmLook
from skinrender.renderer.lighting import Lighting
from skinrender.renderer.prefilter import environment_key, prefiltered_environment
from skinrender.renderer.scene import FrameInputs, Ground, MeshData, RenderSettings
from skinrender.timing import FrameList, FramePlan, bounding_frames, plan_frames, sequence_length

CHUNK_FRAMES = 64  # frames posed per vectorised pass; bounds the memory held for poses


class FrameRenderer(Protocol):
    """What the pipeline needs from a renderer (the real one is renderer.Renderer)."""

    info: dict  # backend and GL strings, for the run report
    timings: dict  # seconds spent per draw_list ("render", "readback")

    def upload(self, meshes: Sequence[MeshData]) -> None: ...
    def render_many(self, frames: Iterable[FrameInputs]) -> Iterator: ...


class Device(Protocol):
    """Where renderers come from (the real one is renderer.RenderDevice; tests pass a fake)."""

    def renderer(self, settings: RenderSettings) -> FrameRenderer: ...


@dataclass
class RunReport:
    model: str
    output: str
    frames: int = 0
    skipped: int = 0
    seconds: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)
    gl: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()  # what the loader repaired or ignored in the model, and output caveats
    legend: list[dict] = field(default_factory=list)  # joints and weights views: joint -> colour
    root_joint: str | None = None  # the joint in-place root motion held (None: root motion kept)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def to_json(self) -> dict:
        return {
            "model": self.model,
            "output": self.output,
            "frames": self.frames,
            "skipped": self.skipped,
            "seconds": round(self.seconds, 4),
            "frames_per_second": round(self.fps, 2),
            "stages": {k: round(v, 4) for k, v in self.stages.items()},
            "gl": self.gl,
            "warnings": list(self.warnings),
            "root_joint": self.root_joint,
            **({"joint_legend": self.legend} if self.legend else {}),
        }


def run(
    job: RenderJob,
    *,
    device: Device | None = None,
    progress: Callable[[int, int], None] | None = None,
    asset: Asset | None = None,
    draw_list: drawlist.DrawList | None = None,
) -> RunReport:
    """Render ``job``. ``progress(done, total)`` is called after each written frame.

    ``device`` makes the renderer (default: a RenderDevice of the job's backend and device, closed
    at the end); a batch worker passes the one it keeps. ``asset`` skips loading, and ``draw_list``
    (of that asset) converting it: with both kept across a model's jobs, the device's renderer keeps
    the meshes it uploaded.
    """
    started = time.perf_counter()
    prepared = prepare(job, asset, draw_list)
    target = output_target(job, prepared.plan)
    todo = plan_outputs(target, prepared.plan.indices, job.output.existing)
    alpha = prepared.background[3] < 1.0
    dropped = alpha_warning(target, alpha)
    report = RunReport(
        prepared.label,
        target.path,  # what was written: out.png of many frames is out_%04d.png
        skipped=len(prepared.plan.indices) - len(todo),
        warnings=prepared.asset.warnings
        + prepared.timeline.warnings
        + (drawlist.light_warnings(prepared.asset) if prepared.punctual else ())
        + ((dropped,) if dropped else ()),
        legend=prepared.legend,
        root_joint=prepared.root_joint,
    )
    if len(todo) == 0:
        report.seconds = time.perf_counter() - started
        return report

    image = job.image
    span = (prepared.plan.indices[0], prepared.plan.indices[-1])  # sorted: the frames this run may write (the lock)
    writer: FrameWriter | None = None
    try:
        with ExitStack() as stack:
            writer = stack.enter_context(
                open_writer(
                    target,
                    fps=prepared.plan.fps,
                    width=image.width,
                    height=image.height,
                    alpha=alpha,
                    spec=job.output,
                    frames=span,
                    count=len(todo),
                    exr_header=lambda index: prepared.exr_header(index, number=target.number(index)),
                    front=prepared.front(target, job.output.thumbnail_time),
                )
            )
            if device is None:
                from skinrender.renderer import RenderDevice

                device = stack.enter_context(RenderDevice(job.backend, job.device))
            renderer = device.renderer(render_settings(job, prepared, writer.wants))
            renderer.upload(prepared.draw_list.meshes)
            report.gl = dict(renderer.info)
            timings_before = dict(renderer.timings)
            for sent, (index, frame) in enumerate(zip(todo, renderer.render_many(prepared.frame_inputs(todo))), 1):
                writer.write(int(index), frame.rgba, frame.depth)
                if progress is not None:
                    progress(sent, len(todo))
            report.stages.update({k: v - timings_before.get(k, 0.0) for k, v in renderer.timings.items()})
            writer.close()
            report.stages["encode"] = writer.encode_seconds
    except KeyboardInterrupt:
        # the writer has already kept every whole frame (and closed a video so that it plays)
        interrupted = Interrupted(_interrupted(target, writer, len(todo)))
        interrupted.frames_published = 0 if writer is None else writer.published
        raise interrupted from None
    except SkinrenderError as exc:
        exc.frames_published = 0 if writer is None else writer.published
        raise
    # What was published, not what was sent: a frame whose finished file appeared meanwhile was kept.
    report.frames, report.skipped = writer.published, report.skipped + writer.kept
    report.stages["sample"] = prepared.sample_seconds
    report.seconds = time.perf_counter() - started
    return report


def _interrupted(target: Target, writer: FrameWriter | None, total: int) -> str:
    """What an interrupted run says it left: the frames its writer published, and where."""
    published = 0 if writer is None else writer.published
    said = f"interrupted after {published} of {total} frames"
    if published == 0:
        return f"{said}; none was written"
    if target.kind == "video":
        return (
            f"{said}; {target.path} holds those {published} frames (an incomplete video: "
            "--skip-existing renders it again)"
        )
    return f"{said}; each is whole, as {target.path}"


def output_target(job: RenderJob, plan: FramePlan) -> Target:
    """Where ``job``'s frames go. OptionError for what the writer would refuse: a video of a frame
    list (a video cannot skip frames), and a video its codec, preset or size cannot be written as
    (:func:`~skinrender.output.video.check_video`; asked of ffmpeg only for a video)."""
    target = parse_target(job.output.path, frame_count=plan.total, first_number=job.output.first_number)
    if target.kind != "video":
        return target
    if isinstance(plan.indices, FrameList):
        raise OptionError(
            f"a video needs one run of consecutive frames; {target.path} cannot skip frames "
            "(write an image sequence for a list of frames)",
            option="frame_range",
            value=spans_text(job.time.frame_range or ()),
        )
    alpha = parse_colour(job.image.background)[3] < 1.0
    check_video(target.format, job.output, width=job.image.width, height=job.image.height, alpha=alpha)
    return target


def render_settings(job: RenderJob, prepared: PreparedJob, output: str) -> RenderSettings:
    """How the renderer draws ``job``'s frames for a writer that wants ``output``."""
    image, light = job.image, job.lighting
    return RenderSettings(
        image.width,
        image.height,
        msaa=image.msaa,
        shade=image.shade,
        background=prepared.background,
        output=output,
        depth=job.output.exr_depth,
        ground=image.ground,
        heat_joints=prepared.heat_joints,
        bones=image.bones,
        lighting=Lighting(light.environment, light.rotation, light.intensity, light.lights),
        film=FilmLook(light.exposure, light.tonemap),
        anisotropy=image.anisotropy,
    )


@dataclass
class PreparedJob:
    """A job made ready to render: the posed model's draw_list, frame plan and cameras."""

    asset: Asset
    label: str
    timeline: Timeline
    plan: FramePlan
    draw_list: drawlist.DrawList
    camera: Camera  # the same for every frame range of the sequence
    background: tuple[float, float, float, float]  # linear RGBA
    chunk: int  # frames posed per vectorised pass (fewer for big hierarchies: Limits.max_pose_bytes)
    sample_seconds: float = 0.0
    ground: Ground | None = None  # the floor under the model's bounds, with --ground
    heat_joints: tuple[int, ...] | None = None  # --joint: its matrices (RenderSettings.heat_joints)
    skeleton: drawlist.Skeleton | None = None  # --bones
    legend: list[dict] = field(default_factory=list)  # the joint colours of the joints and weights views
    model: str = ""  # the model's file name, for EXR headers
    punctual: bool = False  # the file's lights shine (lit view, --lights with file, a scene with lights)

    @property
    def root_joint(self) -> str | None:
        """The name of the joint in-place root motion holds; None when the timeline keeps root motion."""
        if self.timeline.root_motion != "in-place":
            return None
        joint = held_joint(self.asset, self.timeline)
        return None if joint is None else self.asset.nodes.names[joint]

    @property
    def projection(self) -> np.ndarray:
        """(4, 4) float32, the projection of every frame."""
        return self.camera.projection.astype(np.float32)

    def views(self, indices: np.ndarray | Sequence[int]) -> np.ndarray:
        """(F, 4, 4) float32 view matrices of frames ``indices`` of the sequence, as they are rendered."""
        turns = turntable_turns(self.camera.spec, np.asarray(indices), self.plan.total, self.plan.step)
        return self.camera.views(turns).astype(np.float32)

    def front(self, target: Target, time: float | None = None) -> int | None:
        """The frame the output at ``target`` records as standing for it: the one nearest ``time``
        (``--thumbnail-time``), else a turntable's frame facing the model's front (None for other
        cameras; :func:`~skinrender.camera.marked_frame`). Found among a video's own frames, and
        over the whole sequence for image files, so that every chunk of a farm render records the
        same one."""
        plan = self.plan
        frames = plan.indices if target.kind == "video" else range(plan.total)
        return marked_frame(self.camera.spec, frames, plan.total, plan.step, time)

    def exr_header(self, index: int, number: int | None = None) -> dict:
        """The EXR header attributes of frame ``index``: its camera, time and provenance.

        ``frame`` is ``number``, the frame's number on disk (``--first-number`` shifts it, so the
        header matches the file name, as compositors expect); None: ``index``. ``frameTime`` is
        always frame ``index``'s time in the render.
        """
        return camera_header(
            self.views([index])[0],
            self.projection,
            fps=fps_fraction(self.plan.fps),
            frame=index if number is None else number,
            time=float(self.plan.time_of(np.asarray(index))),
            model=self.model,
            software=f"skinrender {__version__}",
        )

    def frame_inputs(self, indices: Iterable[int]) -> Iterator[FrameInputs]:
        """Pose the frames (and place their views) in vectorised chunks and yield each frame's
        renderer inputs; nothing is held beyond one chunk, whatever the number of frames."""
        projection = self.projection
        frames = iter(indices)
        while len(chunk := np.fromiter(itertools.islice(frames, self.chunk), dtype=np.int64)):
            t0 = time.perf_counter()
            world, weights, _ = world_poses(self.asset, self.timeline, self.plan.time_of(chunk))
            matrices = drawlist.frame_matrices(self.asset, self.draw_list, world)
            draws = drawlist.frame_draws(self.asset, self.draw_list, weights)
            views = self.views(chunk)
            bones = drawlist.frame_bones(self.skeleton, world) if self.skeleton is not None else [None] * len(chunk)
            lights = drawlist.frame_lights(self.asset, world) if self.punctual else [None] * len(chunk)
            self.sample_seconds += time.perf_counter() - t0
            for k in range(len(chunk)):
                yield FrameInputs(
                    matrices[k], views[k], projection, draws[k], ground=self.ground, bones=bones[k], lights=lights[k]
                )


def prepare(job: RenderJob, asset: Asset | None = None, draw_list: drawlist.DrawList | None = None) -> PreparedJob:
    """Load and convert (unless given), resolve the timeline, plan the frames and place the camera."""
    if asset is None:
        asset = load_model(job.model, job.limits)
    background = parse_colour(job.image.background)
    timeline = job_timeline(asset, job)
    if job.time.loops is not None and len(timeline.entries) > 1:
        raise OptionError(
            f"repeats one clip seamlessly, but the timeline has {len(timeline.entries)} entries; "
            "use {duration} or {frames}",
            option="loops",
            value=job.time.loops,
            names=("duration", "frames"),
        )
    length = sequence_length(job.time, job.camera, timeline_length(asset, timeline))
    plan = plan_frames(job.time, length, max_frames=job.limits.max_frames)
    if draw_list is None:
        draw_list = drawlist.build_draw_list(asset)
    if not draw_list.items:
        raise OptionError(f"{asset.path}: the scene has no meshes to render")
    heat_joints = None
    if job.image.joint is not None:
        if job.image.shade != "weights":
            raise OptionError(
                "shows one joint's weights; it needs {shade} weights",
                option="joint",
                value=job.image.joint,
                names=("shade",),
            )
        heat_joints = drawlist.heat_matrices(asset, draw_list, job.image.joint)
    if job.image.shade == "lit":
        # Read and prefilter the environment here (once per process, cached), so a bad file fails
        # before any output is opened; the renderer then finds it prefiltered.
        prefiltered_environment(environment_key(job.lighting.environment))
    front = front_vector(job.camera, asset, draw_list) if job.camera.position is None else None
    chunk = chunk_frames(asset.nodes.count, job.limits.max_pose_bytes, most=CHUNK_FRAMES)
    hull = _hull(asset, timeline, draw_list, plan, 4 * chunk)
    ground = None
    if job.image.ground:
        lo, hi = hull.min(axis=0), hull.max(axis=0)
        ground = Ground(float(lo[1]), tuple((lo + hi) / 2), float(np.linalg.norm(hi - lo) / 2))
    camera = place_camera(
        job.camera,
        hull,
        job.image.width / job.image.height,
        plan.total,
        plan.step,
        depth_points=ground.rim() if ground else None,
        front=front,
    )
    legend = drawlist.joint_legend(asset, draw_list) if job.image.shade in ("joints", "weights") else []
    return PreparedJob(
        asset,
        model_label(asset, job.model),
        timeline,
        plan,
        draw_list,
        camera,
        background,
        chunk,
        ground=ground,
        heat_joints=heat_joints,
        skeleton=drawlist.skeleton(asset, draw_list) if job.image.bones else None,
        legend=legend,
        model=os.path.basename(asset.path) if job.model else "dancer",
        punctual=job.image.shade == "lit" and "file" in job.lighting.lights and bool(asset.lights),
    )


def _hull(asset: Asset, timeline: Timeline, draw_list: drawlist.DrawList, plan: FramePlan, chunk: int) -> np.ndarray:
    """(P, 3) points whose convex hull holds the model over the whole sequence.

    Taken over frames that bound every frame's pose (:func:`~skinrender.timing.bounding_frames`:
    as many whatever the frame count), not only this frame range, so every chunk of a farm render
    sees the same auto camera and nothing jitters or crops.
    """
    frames = bounding_frames(
        plan,
        [entry_timing(e, timeline.clips[e.clip]) for e in timeline.entries],
        [[entry_timing(e, timeline.clips[e.clip]) for e in layer.entries] for layer in timeline.layers],
    )
    lo, hi = np.asarray(np.inf), np.asarray(-np.inf)  # 0-d: they broadcast to the first part's (M', 3)
    for part in np.array_split(frames, max(1, -(-len(frames) // chunk))):
        world, weights, _ = world_poses(asset, timeline, plan.time_of(part))
        model = drawlist.build_bounds_model(asset, draw_list, weights)  # morph reach of these frames' weights
        c_lo, c_hi = drawlist.frame_bounds(model, drawlist.frame_matrices(asset, draw_list, world))
        lo, hi = np.minimum(lo, c_lo), np.maximum(hi, c_hi)
    return drawlist.box_corners(lo, hi).reshape(-1, 3)
