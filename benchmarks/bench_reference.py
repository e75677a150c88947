"""skinrender against the Khronos glTF Sample Viewer's renderer, in CIELAB (issue 22 item 5).

    python benchmarks/bench_reference.py [--environment studio,contrast,contrast-face] [--size 384x384]
                                         [--cases NAME,...] [--pictures DIR] [--smoke]

Each case is rendered twice, the same scene in both: the Sample Viewer's renderer (npm
``@khronosgroup/gltf-viewer``, pinned in benchmarks/reference/package.json) in headless Chromium
with WebGL2 on SwiftShader, and ``skinrender render --lights environment``. Then the pictures are
compared over the pixels both cover (alpha >= 128): the silhouettes (pixels covered by one only,
and whether each lies within 1 px of the other's silhouette), mean CIEDE2000, the 95th percentile
of a one-pixel-shift-tolerant CIEDE2000 (each pixel's smallest difference to the reference's
3x3 neighbourhood), and mean ΔL* (skinrender minus reference; positive is lighter). The targets
(issue 22): mean ΔE2000 <= 1.5, p95 <= 4.5, silhouettes within 1 px. A markdown table is printed,
and each case's reference | skinrender | ΔE heat map picture (white at ΔE 10, magenta where one
silhouette only) is written to ``--pictures`` (default /tmp/skinrender-reference).

The same scene:

- Environment: one equirectangular ``.hdr`` for both (flat RGBE scanlines, which both read):
  ``studio`` is skinrender's built-in studio written out; ``contrast`` a high-contrast map made
  here (a dim sky, a small sun of radiance 200 and a warm bright window), its sun near a corner of
  the viewer's cube map; ``contrast-face`` the same with the sun on a face, away from its corners (the
  viewer's diffuse and rough light of the sun depend on where it falls on its cube: see
  RESULTS.md). skinrender gets
  ``--environment-rotation 0``; the viewer, whose equirect lookup is a quarter turn and a mirror
  image away, ``environmentRotation = 270 - 0`` (its default 90 equals skinrender's 180). The
  viewer's IBL intensity is 1 (``iblIntensity``; its ``iblIntensityScale`` is 1 whenever it filters
  in float, which the setup checks), exposure 1 (a linear factor, 2^EV with EV 0), punctual lights
  and the background map off, clear colour transparent black.
- Camera: an explicit perspective camera (``yfov``, ``aspectRatio`` = width / height) put into a
  copy of the model for the viewer, the same ``--camera X,Y,Z --target X,Y,Z --fov DEG`` for
  skinrender: 30 degrees round from +z towards +x, 10 degrees up, framing the rest pose's bounds.
- Time: the first clip at t = 0 in both (the viewer's animation timer paused at 0; skinrender's
  frame 0 of ``--frames 1``); models without clips in their rest pose.
- Film: Khronos PBR Neutral in both, MSAA 4 in both (the viewer's canvas antialiasing),
  anisotropic filtering 16 in both (the viewer turns on its maximum for every mipmapped texture).
  The viewer encodes with ``pow(x, 1 / 2.2)``, not the sRGB curve, and its canvas holds
  premultiplied colour (the MSAA resolve and its blending both weight colour by coverage): its
  pixels are divided by alpha, decoded with 2.2 and re-encoded with sRGB before comparing
  (skinrender's PNG is sRGB with straight alpha).

Install and cache: the viewer is installed with ``npm ci`` into
``~/.cache/skinrender/reference/<version>/`` (``$XDG_CACHE_HOME`` is honoured) the first time,
which needs the npm registry; after that the benchmark works offline. node_modules is not
committed. The page is served from an in-process ``http.server`` on 127.0.0.1 (an ephemeral
port) and Chromium is driven over ``--remote-debugging-pipe`` (tests/fixtures/browser.py), with
a fresh profile and no network use of its own. The viewer prefilters the environment in WebGL,
which takes minutes on SwiftShader, so each environment is loaded once per page and every case
rendered in that page; the reference renders are cached as PNG in ``<cache>/renders/``, keyed by
the hash of the model copy the viewer loads (camera included), of the environment file, the
settings and the viewer's version. A re-run after a skinrender change renders only skinrender.
Every browser wait is bounded (``--timeout`` for the prefilter, 120 s a model). Cases whose
files are absent are skipped with a line; so are Draco-compressed models (the viewer package
ships no Draco decoder). A case the viewer or skinrender fails on is reported and left out of the
table; the others go on. On a 2-core machine the prefiltering takes about 2.5 minutes per
environment, the rest a few seconds a model; a re-run with the references cached, both
environments, under 2 minutes (skinrender on llvmpipe).

To re-run after a renderer change (references from the cache; delete ``<cache>/renders`` to
render them again)::

    PYTHONPATH=$PWD/src python3 benchmarks/bench_reference.py --environment studio,contrast,contrast-face

``--smoke``: no Chromium or npm. A generated sphere grid rendered by skinrender at 64x64 is compared
with itself, with itself shifted by one pixel, and with a colour offset; the table is printed.
"""

from __future__ import annotations

import argparse
import base64
import functools
import hashlib
import http.server
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pygltflib as g

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
PAGE = Path(__file__).resolve().parent / "reference"
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(PAGE))

from delta_e import Comparison, compare, difference_picture, gamma22_to_srgb8, unpremultiply  # noqa: E402

from fixtures.browser import chromium_session, find_chromium, page_errors  # noqa: E402
from fixtures.builders import Builder, save  # noqa: E402
from skinrender.renderer.environment import equirect_directions, studio_environment  # noqa: E402
from skinrender.renderer.prefilter import prefilter, sample_cube, specular_at  # noqa: E402

VIEWER = "@khronosgroup/gltf-viewer"
VERSION = json.loads((PAGE / "package.json").read_text())["dependencies"][VIEWER]
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "skinrender" / "reference" / VERSION
TARGETS = {"mean": 1.5, "p95": 4.5}
FOV = 35.0  # degrees, vertical
AZIMUTH, ELEVATION = 30.0, 10.0  # the camera's direction from the target: round from +z to +x, up
ROTATION = 0.0  # skinrender's --environment-rotation; the viewer's is VIEWER_ROTATION(ROTATION)
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-gpu-watchdog",  # one prefiltering draw takes longer than the watchdog allows
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
    "--mute-audio",
    "--disable-dev-shm-usage",
)
# Known and harmless: the package has no Draco decoder (Draco cases are skipped), and no favicon.
EXPECTED_ERRORS = ("Failed to initalize DracoDecoder", "favicon.ico")
MODEL_TIMEOUT = 120.0


def viewer_rotation(skinrender_rotation: float) -> float:
    """The viewer's ``environmentRotation`` that lights like skinrender's ``--environment-rotation``."""
    return (270.0 - skinrender_rotation) % 360.0


# --- cases -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One model to render: ``path`` is None when its file is absent (``why`` says so)."""

    name: str
    path: Path | None
    why: str = ""


def sphere_grid(folder: Path) -> Path:
    """A 5 x 2 grid of UV spheres made in code: roughness 0 to 1 across, a white metal row over an
    orange dielectric row; returns the .glb path."""
    rings, segments = 32, 64
    theta = np.linspace(0.0, np.pi, rings + 1)[:, None]
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)[None, :]
    normals = np.stack(
        [
            np.sin(theta) * np.sin(phi),
            np.broadcast_to(np.cos(theta), (rings + 1, segments + 1)),
            np.sin(theta) * np.cos(phi),
        ],
        -1,
    ).reshape(-1, 3)
    normals = normals.astype(np.float32)
    grid = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
    indices = np.stack([a, b, c, a, c, d], -1).reshape(-1).astype(np.uint16)
    build = Builder()
    gltf = build.gltf
    position = build.accessor(normals * 0.45, "VEC3", minmax=True)
    normal = build.accessor(normals, "VEC3")
    index = build.accessor(indices, "SCALAR", 5123)
    nodes = []
    for row, (metallic, colour) in enumerate(((1.0, (0.95, 0.95, 0.95, 1.0)), (0.0, (0.9, 0.35, 0.08, 1.0)))):
        for column, roughness in enumerate(np.linspace(0.0, 1.0, 5)):
            gltf.materials.append(
                g.Material(
                    pbrMetallicRoughness=g.PbrMetallicRoughness(
                        baseColorFactor=list(colour), metallicFactor=metallic, roughnessFactor=float(roughness)
                    )
                )
            )
            primitive = g.Primitive(
                attributes=g.Attributes(POSITION=position, NORMAL=normal),
                indices=index,
                material=len(gltf.materials) - 1,
            )
            gltf.meshes.append(g.Mesh(primitives=[primitive]))
            gltf.nodes.append(g.Node(mesh=len(gltf.meshes) - 1, translation=[column - 2.0, 0.5 - row, 0.0]))
            nodes.append(len(gltf.nodes) - 1)
    gltf.scenes = [g.Scene(nodes=nodes)]
    gltf.scene = 0
    return save(build.finish(), folder, "sphere_grid")


def cases(folder: Path) -> list[Case]:
    """The benchmark's cases in order: fixtures made in code, Khronos test models, characters."""
    khronos, models = SHARED / "khronos", SHARED / "models"
    listed = [
        ("sphere grid (generated)", sphere_grid(folder)),
        ("dancer (embedded)", ROOT / "src" / "skinrender" / "data" / "dancer.glb"),
        ("MetalRoughSpheresNoTextures", khronos / "MetalRoughSpheresNoTextures" / "MetalRoughSpheresNoTextures.glb"),
        ("DamagedHelmet", khronos / "DamagedHelmet" / "DamagedHelmet.glb"),
        ("NormalTangentTest", khronos / "NormalTangentTest" / "NormalTangentTest.glb"),
        ("TextureSettingsTest", khronos / "TextureSettingsTest" / "TextureSettingsTest.glb"),
        ("CesiumMan-Draco", khronos / "CesiumMan-Draco" / "CesiumMan.gltf"),
        *((name, models / f"{name}.glb") for name in ("Fox", "Michelle", "Xbot", "Soldier", "CesiumMan")),
    ]
    out = []
    for name, path in listed:
        if not path.is_file():
            out.append(Case(name, None, f"{path} is absent"))
        elif "KHR_draco_mesh_compression" in gltf_json(path).get("extensionsRequired", []):
            out.append(Case(name, None, "Draco-compressed: the viewer package ships no Draco decoder"))
        else:
            out.append(Case(name, path))
    return out


# --- environments ----------------------------------------------------------------------------------


# Where the high-contrast map's sun stands: near the viewer's cube-map corner (x = y = z), where
# its texels are smallest, or on a face away from its corners; the true light of each is the other's turned.
SUN_NEAR_CORNER = (0.5, 0.6, 0.62)
SUN_MID_FACE = (0.0, 0.5, 0.866)


def contrast_environment(height: int = 256, sun_direction: tuple[float, float, float] = SUN_NEAR_CORNER) -> np.ndarray:
    """A high-contrast map: a dim blue sky over a dark ground, a small sun (radiance 200, 3 degrees
    across, towards ``sun_direction``) and a warm window; (height, 2 height, 3) float32 linear radiance."""
    d = equirect_directions(height, 2 * height)
    up = d[..., 1:2]
    sky = np.where(up > 0.0, (0.05, 0.08, 0.15) * (0.4 + up), (0.03, 0.025, 0.02))
    sun = np.array(sun_direction)
    sun /= np.linalg.norm(sun)
    sky = sky + 200.0 * (d @ sun > np.cos(np.radians(1.5)))[..., None]
    window = np.array([-0.8, 0.2, -0.55])
    window /= np.linalg.norm(window)
    sky = sky + np.array([4.0, 2.5, 1.2]) * (d @ window > np.cos(np.radians(12.0)))[..., None]
    return sky.astype(np.float32)


ENVIRONMENTS: dict[str, Callable[[], np.ndarray]] = {
    "studio": studio_environment,
    "contrast": contrast_environment,
    "contrast-face": lambda: contrast_environment(sun_direction=SUN_MID_FACE),
}


def hdr_bytes(radiance: np.ndarray) -> bytes:
    """Radiance RGBE file bytes of an (H, W, 3) linear map, flat scanlines (Ward's float2rgbe)."""
    rgb = radiance.astype(np.float64)
    brightest = rgb.max(axis=-1)
    mantissa, exponent = np.frexp(brightest)
    scale = np.where(brightest > 1e-32, mantissa * 256.0 / np.maximum(brightest, 1e-32), 0.0)
    pixels = np.zeros(rgb.shape[:2] + (4,), np.uint8)
    pixels[..., :3] = np.floor(rgb * scale[..., None])
    pixels[..., 3] = np.where(brightest > 1e-32, exponent + 128, 0)
    height, width = rgb.shape[:2]
    return b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {height} +X {width}\n".encode() + pixels.tobytes()


# --- the scene: camera and the viewer's copy of the model ------------------------------------------


def gltf_json(path: Path) -> dict:
    """The JSON of a .gltf or .glb file."""
    data = path.read_bytes()
    if data[:4] != b"glTF":
        return json.loads(data)
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20 : 20 + length])


@dataclass(frozen=True)
class View:
    """A camera: eye and target in world space, vertical field of view in degrees."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov: float

    def flags(self) -> list[str]:
        """skinrender's camera options for this view."""
        return [
            "--camera",
            ",".join(f"{v:.6g}" for v in self.eye),
            "--target",
            ",".join(f"{v:.6g}" for v in self.target),
            "--fov",
            f"{self.fov:g}",
        ]


def frame_view(path: Path, aspect: float) -> View:
    """A view of the model's rest-pose bounds (``skinrender info``) from AZIMUTH and ELEVATION."""
    info = subprocess.run(
        [sys.executable, "-m", "skinrender", "info", "--json", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    bounds = json.loads(info.stdout)["bounds"]
    low, high = np.array(bounds["min"]), np.array(bounds["max"])
    centre, radius = (low + high) / 2.0, float(np.linalg.norm(high - low)) / 2.0
    half = np.radians(FOV) / 2.0
    fit = min(half, np.arctan(np.tan(half) * aspect))  # the narrower of the two half-angles
    azimuth, elevation = np.radians(AZIMUTH), np.radians(ELEVATION)
    direction = np.array([np.cos(elevation) * np.sin(azimuth), np.sin(elevation), np.cos(elevation) * np.cos(azimuth)])
    eye = centre + direction * radius / np.sin(fit) * 1.05
    return View(tuple(eye.tolist()), tuple(centre.tolist()), FOV)


def look_rotation(eye: np.ndarray, target: np.ndarray) -> list[float]:
    """The (x, y, z, w) rotation of a glTF camera node at ``eye`` looking at ``target``, +y up (a glTF
    camera looks down its -z)."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    m = np.stack([right, up, -forward], axis=1)  # columns: the camera's axes in world space
    w = np.sqrt(max(1.0 + np.trace(m), 1e-12)) / 2.0
    if w > 1e-3:
        x, y, z = (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w)
    else:  # a half turn: take the axis from the largest diagonal term
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2.0
        q = np.zeros(3)
        q[i], q[j], q[k] = s / 4.0, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
        x, y, z, w = *q, (m[k, j] - m[j, k]) / s
    return [float(x), float(y), float(z), float(w)]


def with_camera(doc: dict, view: View, aspect: float) -> tuple[dict, int]:
    """A copy of glTF JSON ``doc`` with a perspective camera node for ``view`` in its scene; returns
    the copy and the camera's index."""
    doc = json.loads(json.dumps(doc))
    eye, target = np.array(view.eye), np.array(view.target)
    distance = float(np.linalg.norm(target - eye))
    doc.setdefault("cameras", []).append(
        {
            "type": "perspective",
            "perspective": {
                "yfov": float(np.radians(view.fov)),
                "aspectRatio": aspect,
                "znear": distance / 100.0,
                "zfar": distance * 100.0,
            },
        }
    )
    doc.setdefault("nodes", []).append(
        {"camera": len(doc["cameras"]) - 1, "translation": list(view.eye), "rotation": look_rotation(eye, target)}
    )
    scene = doc.get("scene", 0)
    doc["scenes"][scene].setdefault("nodes", []).append(len(doc["nodes"]) - 1)
    return doc, len(doc["cameras"]) - 1


def viewer_copy(path: Path, view: View, aspect: float, folder: Path) -> tuple[Path, int]:
    """Write the viewer's copy of the model (with the camera) into ``folder``: a .glb keeps its BIN
    chunk; a .gltf is written beside copies of the files of its own folder. Returns the copy's path
    and the camera index."""
    data = path.read_bytes()
    doc, camera = with_camera(gltf_json(path), view, aspect)
    text = json.dumps(doc).encode()
    if data[:4] == b"glTF":
        json_length = struct.unpack_from("<I", data, 12)[0]
        rest = data[20 + json_length :]  # the BIN chunk, header and all, unchanged
        text += b" " * (-len(text) % 4)
        chunk = struct.pack("<II", len(text), 0x4E4F534A) + text
        out = folder / f"{hashlib.sha256(data).hexdigest()[:16]}.glb"
        out.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunk) + len(rest)) + chunk + rest)
        return out, camera
    copy = folder / hashlib.sha256(data).hexdigest()[:16]
    shutil.copytree(path.parent, copy, dirs_exist_ok=True)
    out = copy / path.name
    out.write_bytes(text)
    return out, camera


# --- the reference renderer ------------------------------------------------------------------------


def install_viewer() -> Path:
    """The viewer's dist folder, installed with ``npm ci`` into the cache when missing."""
    dist = CACHE / "node_modules" / VIEWER / "dist"
    installed = CACHE / "node_modules" / VIEWER / "package.json"
    if installed.is_file() and json.loads(installed.read_text())["version"] == VERSION:
        return dist
    print(f"installing {VIEWER} {VERSION} into {CACHE} (npm ci; needs the npm registry once)", flush=True)
    CACHE.mkdir(parents=True, exist_ok=True)
    for name in ("package.json", "package-lock.json"):
        shutil.copyfile(PAGE / name, CACHE / name)
    npm = shutil.which("npm")
    if npm is None:
        raise SystemExit("npm is not installed: it is needed once, to install the reference viewer")
    try:
        subprocess.run([npm, "ci", "--ignore-scripts", "--no-audit", "--no-fund"], cwd=CACHE, check=True, timeout=600)
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as error:
        raise SystemExit(f"npm ci in {CACHE} failed ({error}); it needs the npm registry the first time") from None
    return dist


@contextmanager
def serve(root: Path) -> Iterator[str]:
    """Serve ``root`` on 127.0.0.1 (an ephemeral port) from a thread; yields the base URL."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, format, *args) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        thread.join(timeout=5)
        server.server_close()


@dataclass(frozen=True)
class Job:
    """One reference render: the model copy (under the served root), its camera, where to cache it."""

    name: str
    model: Path
    camera: int
    png: Path


def _evaluate(pipe, session: str, expression: str, timeout: float):
    """Run ``expression`` (awaited) in the page within ``timeout`` seconds; its value, or RuntimeError."""
    pipe.deadline = time.monotonic() + timeout
    reply = pipe.call("Runtime.evaluate", session, expression=expression, awaitPromise=True, returnByValue=True)
    if "exceptionDetails" in reply:
        details = reply["exceptionDetails"]
        raise RuntimeError(details.get("exception", {}).get("description") or details.get("text"))
    return reply["result"].get("value")


def render_references(
    root: Path, environment: str, jobs: list[Job], size: tuple[int, int], settings: dict, timeout: float
) -> dict:
    """Render ``jobs`` in one page session (the environment prefiltered once) and write their PNGs;
    returns what the page said of its context (renderer, float filtering, seconds)."""
    chromium = find_chromium()
    if chromium is None:
        raise SystemExit("Chromium is not installed (Debian: apt-get install chromium)")
    width, height = size
    with (
        serve(root) as base,
        chromium_session(chromium, timeout=60.0, size=size, flags=CHROMIUM_FLAGS) as (pipe, session),
    ):
        pipe.call("Page.navigate", session, url=f"{base}/index.html")
        pipe.wait_for("Page.loadEventFired")
        deadline = time.monotonic() + 30.0
        while not _evaluate(pipe, session, "window.referenceReady === true", 10.0):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the reference page did not load: {page_errors(pipe.events)}")
            time.sleep(0.1)
        started = time.monotonic()
        context = _evaluate(
            pipe, session, f"referenceSetup({width}, {height}, {json.dumps(environment)}, 'sheen_E.png')", timeout
        )
        for number, job in enumerate(jobs):
            arguments = json.dumps({**settings, "camera": job.camera})
            url = json.dumps(job.model.relative_to(root).as_posix())
            # The first render waits for the prefiltering queued by the setup.
            try:
                answer = _evaluate(
                    pipe, session, f"referenceRender({url}, {arguments})", timeout if number == 0 else MODEL_TIMEOUT
                )
            except RuntimeError as error:  # this model only; a timeout ends the session
                print(f"  reference {job.name}: failed: {error}", flush=True)
                continue
            if number == 0:
                context["seconds"] = time.monotonic() - started
            rgba = np.frombuffer(base64.b64decode(answer["pixels"]), np.uint8).reshape(height, width, 4)[::-1]
            job.png.parent.mkdir(parents=True, exist_ok=True)
            iio.imwrite(job.png.with_suffix(".tmp.png"), rgba)
            job.png.with_suffix(".tmp.png").replace(job.png)
            gl_error = f" (the viewer left GL error {answer['glError']:#x})" if answer["glError"] else ""
            print(f"  reference {job.name}: rendered{gl_error}", flush=True)
        errors = [e for e in page_errors(pipe.events) if not any(known in e for known in EXPECTED_ERRORS)]
        if errors:
            print("  page errors: " + "; ".join(errors), flush=True)
    return context


def chromium_version() -> str:
    """The installed Chromium's version line."""
    chromium = find_chromium()
    if chromium is None:
        return "none"
    out = subprocess.run([chromium, "--version"], capture_output=True, text=True, timeout=30)
    return out.stdout.strip()


# --- skinrender ------------------------------------------------------------------------------------


def render_skinrender(
    model: Path, view: View, environment: Path, size: tuple[int, int], out: Path, msaa: int = 4
) -> np.ndarray:
    """skinrender's picture of ``model`` at t = 0 of its first clip, lit by the environment alone."""
    command = [
        sys.executable, "-m", "skinrender", "render", str(model), "--out", str(out), "--frames", "1",
        "--size", f"{size[0]}x{size[1]}", "--msaa", str(msaa), "--anisotropy", "16", "--lights", "environment",
        "--environment", str(environment), "--environment-rotation", f"{ROTATION:g}", "--tonemap", "neutral",
        "--exposure", "0", "--background", "transparent", "--overwrite", "--quiet", *view.flags(),
    ]  # fmt: skip
    subprocess.run(command, check=True, timeout=600)
    return iio.imread(out)


# --- the table -------------------------------------------------------------------------------------

HEADER = "| case | mean ΔE2000 | p95 shift-tolerant ΔE2000 | mean ΔL* | silhouette px off (within 1 px?) |"


def row(label: str, result: Comparison) -> str:
    """One markdown row of the table; misses of a target are in bold."""

    def mark(value: float, target: float) -> str:
        return f"**{value:.2f}**" if value > target else f"{value:.2f}"

    within = "yes" if result.silhouette_within_1px else "**no**"
    return (
        f"| {label} | {mark(result.mean_delta_e, TARGETS['mean'])} | {mark(result.p95_shift_tolerant, TARGETS['p95'])} "
        f"| {result.mean_delta_l:+.2f} | {result.silhouette_off} ({within}) |"
    )


def smoke(folder: Path) -> None:
    """The comparison on skinrender against itself: unchanged, shifted by 1 px, and lighter."""
    model = sphere_grid(folder)
    view = frame_view(model, 1.0)
    environment = folder / "studio.hdr"
    environment.write_bytes(hdr_bytes(studio_environment()))
    picture = render_skinrender(model, view, environment, (64, 64), folder / "smoke.png", msaa=0)
    lighter = picture.copy()
    lighter[..., :3] = np.clip(picture[..., :3].astype(int) + 8, 0, 255).astype(np.uint8)
    print(HEADER)
    print("|---|---:|---:|---:|---:|")
    print(row("smoke: itself", compare(picture, picture)))
    print(row("smoke: shifted 1 px", compare(picture, np.roll(picture, 1, axis=1))))
    print(row("smoke: colour offset +8", compare(picture, lighter)))
    print()
    print_integrals({"contrast": contrast_environment(64)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--environment", default="studio", help="comma-separated: studio, contrast, contrast-face (default: studio)"
    )
    parser.add_argument("--size", default="384x384", help="WxH (default: 384x384)")
    parser.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    parser.add_argument("--pictures", type=Path, default=Path(tempfile.gettempdir()) / "skinrender-reference")
    parser.add_argument(
        "--timeout", type=float, default=1800.0, help="seconds the viewer may take to prefilter (default: 1800)"
    )
    parser.add_argument("--smoke", action="store_true", help="no browser: the comparison on skinrender's own picture")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="skinrender-reference-") as temp:
        folder = Path(temp)
        if args.smoke:
            smoke(folder)
            return
        width, height = (int(v) for v in args.size.lower().split("x"))
        compare_all(args, folder, (width, height))


def compare_all(args: argparse.Namespace, folder: Path, size: tuple[int, int]) -> None:
    """The full benchmark: reference renders (cached), skinrender renders, the table."""
    environments = [n.strip() for n in args.environment.split(",") if n.strip()]
    if not set(environments) <= set(ENVIRONMENTS):
        raise SystemExit(f"--environment takes {', '.join(ENVIRONMENTS)}, not {args.environment!r}")
    names = {n.strip() for n in args.cases.split(",") if n.strip()}
    every = cases(folder)
    unknown = names - {case.name for case in every}
    if unknown:
        raise SystemExit(f"unknown cases {sorted(unknown)}; the cases are: {', '.join(case.name for case in every)}")
    chosen = [case for case in every if not names or case.name in names]
    for case in chosen:
        if case.path is None:
            print(f"skipped {case.name}: {case.why}")
    chosen = [case for case in chosen if case.path is not None]
    aspect = size[0] / size[1]
    views = {case.name: frame_view(case.path, aspect) for case in chosen if case.path is not None}
    root = folder / "root"
    root.mkdir()
    (root / "viewer").symlink_to(install_viewer())
    shutil.copyfile(PAGE / "index.html", root / "index.html")
    iio.imwrite(root / "sheen_E.png", np.full((8, 8), 255, np.uint8))  # sheen is unused by every case
    args.pictures.mkdir(parents=True, exist_ok=True)
    results: list[tuple[str, Comparison]] = []
    for environment_name in environments:
        hdr = root / f"{environment_name}.hdr"
        hdr.write_bytes(hdr_bytes(ENVIRONMENTS[environment_name]()))
        settings = {
            "iblIntensity": 1.0,
            "exposure": 2.0**0.0,
            "environmentRotation": viewer_rotation(ROTATION),
            "toneMap": "Khronos PBR Neutral",
        }
        key_base = json.dumps(
            {
                "version": VERSION,
                "size": size,
                "settings": settings,
                "environment": hashlib.sha256(hdr.read_bytes()).hexdigest(),
            }
        )
        jobs = {}
        for case in chosen:
            assert case.path is not None
            copy, camera = viewer_copy(case.path, views[case.name], aspect, root)
            key = hashlib.sha256((key_base + hashlib.sha256(copy.read_bytes()).hexdigest()).encode()).hexdigest()[:24]
            jobs[case.name] = Job(case.name, copy, camera, CACHE / "renders" / f"{key}.png")
        missing = [job for job in jobs.values() if not job.png.is_file()]
        print(
            f"{environment_name}: {len(jobs) - len(missing)} reference renders cached, {len(missing)} to render",
            flush=True,
        )
        if missing:
            context = render_references(root, hdr.name, missing, size, settings, args.timeout)
            print(f"  viewer context: {json.dumps(context)}", flush=True)
        for case in chosen:
            assert case.path is not None
            label = f"{case.name}, {environment_name}"
            if not jobs[case.name].png.is_file():
                print(f"  {label}: no reference render, left out of the table")
                continue
            reference = unpremultiply(iio.imread(jobs[case.name].png))
            reference = np.concatenate([gamma22_to_srgb8(reference[..., :3]), reference[..., 3:]], -1)
            try:
                ours = render_skinrender(case.path, views[case.name], hdr, size, folder / "ours.png")
            except subprocess.CalledProcessError as error:  # this case only: its message is on stderr
                print(f"  {label}: skinrender exited {error.returncode}, left out of the table")
                continue
            result = compare(reference, ours)
            slug = "".join(c if c.isalnum() else "_" for c in label).strip("_")
            iio.imwrite(args.pictures / f"{slug}.png", difference_picture(reference, ours, result))
            results.append((label, result))
            print(f"  {row(label, result)}", flush=True)
    print()
    print(f"{VIEWER} {VERSION}, {chromium_version()}, {size[0]}x{size[1]}; pictures in {args.pictures}")
    print(f"targets: mean ΔE2000 <= {TARGETS['mean']}, p95 shift-tolerant <= {TARGETS['p95']}, silhouettes within 1 px")
    print(HEADER)
    print("|---|---:|---:|---:|---:|")
    for label, result in results:
        print(row(label, result))
    print()
    print_integrals({name: ENVIRONMENTS[name]() for name in environments})


INTEGRAL_HEADER = (
    "| map | normal | E/π brute force | irradiance cube | roughness 1 brute force | chain at roughness 1 |"
)


def print_integrals(maps: dict[str, np.ndarray]) -> None:
    """skinrender's diffuse light and roughest specular level of each map against brute force:
    E(n)/π and the split-sum roughness-1 level (V = N = R; GGX at alpha 1 weights a direction by
    n.l alone), summed over every texel with its solid angle, for normals towards the map's
    brightest texel, 30 degrees off it, and straight up. Luminance (Rec. 709)."""
    print(INTEGRAL_HEADER)
    print("|---|---|---:|---:|---:|---:|")
    for name, radiance in maps.items():
        height, width = radiance.shape[:2]
        polar = np.linspace(0.0, np.pi, height + 1)
        rows = (2.0 * np.pi / width) * (np.cos(polar[:-1]) - np.cos(polar[1:]))  # solid angle of a texel, by row
        directions = equirect_directions(height, width).reshape(-1, 3)
        solid = np.repeat(rows, width)
        luminance = radiance.reshape(-1, 3).astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
        bright = directions[np.argmax(luminance)]
        aside = np.cross(bright, (0.0, 1.0, 0.0) if abs(bright[1]) < 0.9 else (1.0, 0.0, 0.0))
        aside /= np.linalg.norm(aside)
        normals = {
            "brightest": bright,
            "30° off": np.cos(np.radians(30)) * bright + np.sin(np.radians(30)) * aside,
            "up": np.array([0.0, 1.0, 0.0]),
        }
        prefiltered = prefilter(radiance)
        for label, normal in normals.items():
            weights = np.clip(directions @ normal, 0.0, None) * solid
            irradiance = float(weights @ luminance) / np.pi
            rough = float(weights @ luminance / weights.sum())
            lum = np.array([0.2126, 0.7152, 0.0722])
            cube = float(sample_cube(prefiltered.irradiance, normal[None])[0] @ lum)
            chain = float(specular_at(prefiltered.specular, 1.0, normal[None])[0] @ lum)
            print(f"| {name} | {label} | {irradiance:.4f} | {cube:.4f} | {rough:.4f} | {chain:.4f} |")


if __name__ == "__main__":
    main()
