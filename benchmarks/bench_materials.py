"""Cost of the material inputs in the lit view: CPU time per 1280x720 MSAA 4 frame of a textured model,
with every texture slot the file has, and with some slots dropped.

    python benchmarks/bench_materials.py [MODEL] [--frames 20] [--repeats 3] [--smoke]

MODEL defaults to ../shared/khronos/DamagedHelmet/DamagedHelmet.glb (every core texture: base
colour, metallic-roughness, normal, occlusion, emissive), or where that is absent a generated
panel with the same five textures. Render + readback only (no encoding), after a warm-up; the
best of ``--repeats`` runs per case is printed, as the CPU is shared. ``--smoke``: 64x64 frames,
2 frames, one run (checks that it runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

from skinrender.gltf import load_asset
from skinrender.job import CameraSpec, ImageSpec, OutputSpec, RenderJob, TimeSpec
from skinrender.pipeline import prepare, render_settings
from skinrender.renderer import RenderDevice

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from fixtures import builders  # noqa: E402 (after the path): the panel of the tests' material fixtures
from fixtures.materials import noise_image, panel  # noqa: E402

HELMET = ROOT.parent / "shared" / "khronos" / "DamagedHelmet" / "DamagedHelmet.glb"
SIZE = (1280, 720, 4)
CASES = [
    ("every texture", ()),
    ("without occlusion, emissive", ("occlusion_texture", "emissive_texture")),
    ("base colour and normal only", ("metallic_roughness_texture", "occlusion_texture", "emissive_texture")),
]


def textured_panel(folder: Path) -> Path:
    """A .glb panel whose material reads every core texture, each a 64x64 noise image."""
    material = {
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 1}},
        "normalTexture": {"index": 2},
        "occlusionTexture": {"index": 3},
        "emissiveTexture": {"index": 4},
        "emissiveFactor": [1.0, 1.0, 1.0],
    }
    doc, blob = panel(material, [noise_image(64, seed) for seed in range(5)])
    return builders.save_dict(doc, blob, folder, "textured_panel", "glb")


def cpu_ms_per_frame(path: str, drop: tuple[str, ...], frames: int, size: tuple[int, int, int]) -> float:
    asset = load_asset(path)
    materials = tuple(dataclasses.replace(m, **dict.fromkeys(drop)) for m in asset.materials)
    asset = dataclasses.replace(asset, materials=materials)
    job = RenderJob(
        model=path,
        timeline=None,
        output=OutputSpec(path="unused.png"),
        time=TimeSpec(frames=1),
        image=ImageSpec(width=size[0], height=size[1], msaa=size[2]),
        camera=CameraSpec(),
    )
    shot = prepare(job, asset)
    with RenderDevice(job.backend, job.device) as device:
        renderer = device.renderer(render_settings(job, shot, "srgb8"))
        renderer.upload(shot.draw_list.meshes)
        frame = next(shot.frame_inputs(shot.plan.indices))
        list(renderer.render_many([frame] * 3))  # warm-up: programs compiled, textures resident
        start = time.process_time()
        list(renderer.render_many([frame] * frames))
        return (time.process_time() - start) / frames * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", nargs="?", help="a glTF file (default: DamagedHelmet, else a generated panel)")
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--smoke", action="store_true", help="64x64, 2 frames, one run: checks that the benchmark runs")
    args = parser.parse_args()
    size = (64, 64, 4) if args.smoke else SIZE
    if args.smoke:
        args.frames, args.repeats = 2, 1
    with tempfile.TemporaryDirectory() as folder:
        model = args.model or str(HELMET)
        if args.model is None and not HELMET.is_file():
            print(f"{HELMET} not found: a generated panel with the five core textures instead")
            model = str(textured_panel(Path(folder)))
        for label, drop in CASES:
            best = min(cpu_ms_per_frame(model, drop, args.frames, size) for _ in range(args.repeats))
            print(f"{Path(model).name}  {label:32s} {best:6.1f} ms CPU/frame")


if __name__ == "__main__":
    main()
