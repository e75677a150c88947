"""A video's codec, preset, pixel format and container are checked when the job is planned: a
render, its --dry-run and a batch manifest refuse a bad one in one line, exit 2, before any frame."""

from __future__ import annotations

import os
import stat
import subprocess
import textwrap
import time

import pytest

import skinrender.pipeline
import skinrender.renderer
from skinrender.batch import load_manifest
from skinrender.cli import main
from skinrender.errors import OptionError
from skinrender.output import encoders
from skinrender.output.encoders import check_encoding, video_encoders
from tests.unit.test_video_supervision import _alive

RENDER = ["--anim", "rumba", "--frames", "2", "--size", "64x64"]


@pytest.fixture
def no_rendering(monkeypatch):
    """Any frame about to be rendered or written fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("work started: a GL device or writer was opened")

    monkeypatch.setattr(skinrender.renderer, "RenderDevice", refuse)
    monkeypatch.setattr(skinrender.pipeline, "open_writer", refuse)


def _refused(argv, capsys, tmp_path) -> str:
    """The one line a refused render prints; nothing is left in ``tmp_path``."""
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert os.listdir(tmp_path) == []
    return err


@pytest.mark.parametrize("dry_run", [[], ["--dry-run"]])
def test_bad_codec_exits_2_before_any_frame_and_under_dry_run(dry_run, no_rendering, tmp_path, capsys):
    out = str(tmp_path / "walk.mp4")
    err = _refused([*RENDER, "--codec", "lbx264", "--out", out, *dry_run], capsys, tmp_path)
    assert err.startswith("error: --codec lbx264: this ffmpeg has no video encoder of that name")
    assert "did you mean libx264" in err


@pytest.mark.parametrize(
    ("args", "out", "expected"),
    [
        (["--preset", "fastest"], "a.mp4", "error: --preset fastest: libx264 takes one of ultrafast, "),
        (["--preset", "slow"], "a.webm", "error: --preset slow: libvpx-vp9 has no speed presets"),
        (["--codec", "prores_ks"], "a.mp4", "error: --codec prores_ks: .mp4 cannot hold prores video"),
        (["--codec", "libx264"], "a.gif", "error: --codec libx264: .gif cannot hold h264 video; use gif"),
        (["--codec", "libx264"], "a.mov", "error: --codec libx264: .mov cannot hold h264 video"),
        (["--size", "65x64"], "a.mp4", "error: --size 65x64: mp4 output needs even width and height"),
    ],
)
def test_codec_preset_container_and_size_are_refused_under_dry_run(args, out, expected, tmp_path, capsys):
    argv = [*RENDER, *args, "--out", str(tmp_path / out), "--dry-run"]
    assert _refused(argv, capsys, tmp_path).startswith(expected)


def test_a_pixel_format_the_encoder_lacks_is_refused(tmp_path):
    """The stub's AV1 encoder takes yuv420p but not yuva420p, a transparent webm's pixel format."""
    ffmpeg = _stub_ffmpeg(tmp_path)
    with pytest.raises(OptionError) as refused:
        check_encoding(ffmpeg, "webm", "svtfake", None, "yuva420p", alpha=True)
    assert refused.value.spelled("flag") == (
        "--codec svtfake: svtfake cannot encode yuva420p, the pixel format of .webm video with a transparent "
        "background; use libvpx-vp9, or an opaque --background"
    )
    check_encoding(ffmpeg, "webm", "svtfake", None, "yuv420p")


@pytest.mark.parametrize(
    ("codec", "preset", "out", "typo"),
    [
        ("libx264", "veryslow", "a.mp4", ["--preset", "veryslw"]),
        ("libx264", "3", "a.mp4", ["--preset", "10"]),
        ("libvpx-vp9", None, "a.mp4", ["--codec", "libvpx-vp8"]),
        ("libx265", "ultrafast", "a.mp4", ["--preset", "ultra"]),
        ("gif", None, "a.gif", ["--preset", "fast"]),
        ("prores_ks", None, "a.mov", ["--codec", "prores"]),
    ],
)
def test_a_good_codec_and_preset_pass_and_their_typo_is_refused(codec, preset, out, typo, tmp_path, capsys):
    if codec not in (video_encoders(_bundled_ffmpeg()) or {}):
        pytest.skip(f"this ffmpeg has no {codec}")
    good = {"--codec": codec, **({"--preset": preset} if preset else {})}
    argv = [*RENDER, "--out", str(tmp_path / out), "--dry-run"]
    assert main([*argv, *(word for pair in good.items() for word in pair)]) == 0
    capsys.readouterr()
    bad = {**good, typo[0]: typo[1]}
    _refused([*argv, *(word for pair in bad.items() for word in pair)], capsys, tmp_path)


def test_an_image_sequence_never_asks_ffmpeg(monkeypatch, tmp_path):
    def refuse(*args, **kwargs):
        raise AssertionError("ffmpeg was asked for a PNG render")

    monkeypatch.setattr(encoders, "video_encoders", refuse)
    assert main([*RENDER, "--preset", "slow", "--out", str(tmp_path / "frames/"), "--dry-run"]) == 0


def test_a_manifest_job_with_a_bad_codec_fails_when_planned(tmp_path, capsys):
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        textwrap.dedent(
            """\
            [defaults]
            size = "64x64"
            frames = 2
            [[job]]
            out = "bad.mp4"
            codec = "nope"
            [[job]]
            out = "good.mp4"
            """
        )
    )
    bad, good = load_manifest(str(manifest))
    assert bad.error is not None and bad.error.startswith('codec = "nope": this ffmpeg has no video encoder')
    assert good.error is None
    assert main(["batch", str(manifest), "--list"]) == 2
    assert 'cannot run: codec = "nope"' in capsys.readouterr().out


# -- what ffmpeg says, from a stub: the parsing, the cache, the timeout ---------------------------------

_ENCODERS = """\
Encoders:
 V..... = Video
 A..... = Audio
 ------
 V....D libx264              libx264 H.264 / AVC / MPEG-4 AVC / MPEG-4 part 10 (codec h264)
 V....D hwfake               a hardware H.264 encoder (codec h264)
 V..... svtfake              an AV1 encoder (codec av1)
 V....D libvpx-vp9           libvpx VP9 (codec vp9)
 A....D aac                  AAC (Advanced Audio Coding)
"""
_HELP = {
    "libx264": """\
Encoder libx264 [libx264 H.264 / AVC / MPEG-4 AVC / MPEG-4 part 10]:
    Supported pixel formats: yuv420p yuv444p
libx264 AVOptions:
  -preset            <string>     E..V....... Set the encoding preset (cf. x264 --fullhelp) (default "medium")
  -tune              <string>     E..V....... Tune the encoding params (cf. x264 --fullhelp)
""",
    "hwfake": """\
Encoder hwfake [a hardware H.264 encoder]:
    Supported pixel formats: yuv420p nv12
hwfake AVOptions:
  -preset            <int>        E..V....... Set the encoding preset (from 0 to 9) (default p4)
     slow            0            E..V....... hq 2 passes
     p4              6            E..V....... medium (default)
  -tune              <int>        E..V....... Set the encoding tuning info (from 1 to 4) (default hq)
     hq              1            E..V....... High quality
""",
    "svtfake": """\
Encoder svtfake [an AV1 encoder]:
    Supported pixel formats: yuv420p yuv420p10le
svtfake AVOptions:
  -preset            <int>        E..V....... Encoding preset (from -2 to 13) (default -2)
""",
    "libvpx-vp9": """\
Encoder libvpx-vp9 [libvpx VP9]:
    Supported pixel formats: yuv420p yuva420p
libvpx-vp9 encoder AVOptions:
  -deadline          <int>        E..V....... Time to spend encoding (default good)
     best            0            E..V.......
""",
}


def _stub_ffmpeg(tmp_path, log=None, sleep: float = 0) -> str:
    """An ``ffmpeg`` that answers ``-encoders`` and ``-h encoder=NAME`` from the texts above,
    each call appended to ``log``."""
    answers = tmp_path / "answers"
    answers.mkdir(exist_ok=True)
    (answers / "encoders").write_text(_ENCODERS)
    for name, text in _HELP.items():
        (answers / f"encoder={name}").write_text(text)
    script = tmp_path / "ffmpeg"
    script.write_text(
        "#!/bin/sh\n"
        + (f"echo \"$@\" >> '{log}'\n" if log else "")
        + (f"exec sleep {sleep}\n" if sleep else "")
        + f'case "$2" in -encoders) cat \'{answers}/encoders\';; -h) cat "{answers}/$3";; esac\n'
    )
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return str(script)


def _bundled_ffmpeg() -> str:
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


@pytest.mark.parametrize(
    ("codec", "preset", "refusal"),
    [
        ("libx264", "placebo", None),
        ("libx264", "9", None),
        ("libx264", "quick", "--preset quick: libx264 takes one of ultrafast, superfast, veryfast, faster, fast, "
         "medium, slow, slower, veryslow, placebo (or a number from 0 to 9)"),
        ("hwfake", "p4", None),
        ("hwfake", "7", None),
        ("hwfake", "p9", "--preset p9: hwfake takes one of slow, p4 (or a number from 0 to 9)"),
        ("svtfake", "-2", None),
        ("svtfake", "14", "--preset 14: svtfake takes a number from -2 to 13"),
        ("libvpx-vp9", "good", "--preset good: libvpx-vp9 has no speed presets; leave it out"),
        ("aac", None, "--codec aac: this ffmpeg has no video encoder of that name; for .mp4 it has libx264, "
         "libvpx-vp9, hwfake, svtfake"),
    ],
)  # fmt: skip
def test_presets_are_checked_against_what_the_encoder_names(codec, preset, refusal, tmp_path):
    ffmpeg = _stub_ffmpeg(tmp_path)
    if refusal is None:
        check_encoding(ffmpeg, "mp4", codec, preset, "yuv420p")
        return
    with pytest.raises(OptionError) as refused:
        check_encoding(ffmpeg, "mp4", codec, preset, "yuv420p")
    assert refused.value.spelled("flag") == refusal


def test_ffmpeg_is_asked_once_per_process_with_no_stdin_and_a_deadline(tmp_path, monkeypatch):
    log = tmp_path / "calls"
    ffmpeg = _stub_ffmpeg(tmp_path, log)
    seen = []
    popen = subprocess.Popen

    class Spy(popen):  # type: ignore[misc, valid-type]
        def __init__(self, *args, **kwargs):
            seen.append(kwargs)
            super().__init__(*args, **kwargs)

        def communicate(self, *args, **kwargs):
            seen.append(kwargs)
            return super().communicate(*args, **kwargs)

    monkeypatch.setattr(encoders.subprocess, "Popen", Spy)
    for _ in range(3):
        check_encoding(ffmpeg, "mp4", "libx264", "slow", "yuv420p")
        check_encoding(ffmpeg, "webm", None, None, "yuva420p")
    assert log.read_text().splitlines() == [
        "-hide_banner -encoders",
        "-hide_banner -h encoder=libx264",
        "-hide_banner -h encoder=libvpx-vp9",
    ]
    started, waited = seen[0::2], seen[1::2]
    assert all(kw["stdin"] is subprocess.DEVNULL and kw["start_new_session"] for kw in started)
    assert [kw["timeout"] for kw in waited] == [encoders.QUERY_SECONDS] * 3


def test_an_ffmpeg_that_hangs_is_killed_with_what_it_started(tmp_path, monkeypatch):
    """A query that does not answer in time is given up, and its process group killed: a child
    that holds the pipe open does not keep the planning waiting."""
    monkeypatch.setattr(encoders, "QUERY_SECONDS", 0.5)
    ffmpeg = tmp_path / "ffmpeg"
    ffmpeg.write_text(f"#!/bin/sh\nsleep 60 &\necho $! > '{tmp_path}/child'\nwait\n")
    ffmpeg.chmod(0o755)
    started = time.monotonic()
    check_encoding(str(ffmpeg), "mp4", "nope", None, "yuv420p")  # nothing to check against: the writer will say
    assert time.monotonic() - started < 10
    child = int((tmp_path / "child").read_text())
    time.sleep(0.1)
    assert not _alive(child)


def test_an_ffmpeg_that_does_not_answer_refuses_nothing_within_its_deadline(tmp_path, monkeypatch):
    monkeypatch.setattr(encoders, "QUERY_SECONDS", 0.5)
    ffmpeg = _stub_ffmpeg(tmp_path, sleep=30)
    check_encoding(ffmpeg, "mp4", "nope", "nope", "yuv420p")  # nothing to check against: the writer will say
    assert video_encoders(ffmpeg) is None
    silent = tmp_path / "silent"
    silent.write_text("#!/bin/sh\nexit 0\n")  # succeeds and lists nothing: no ffmpeg to go by either
    silent.chmod(0o755)
    check_encoding(str(silent), "mp4", "nope", None, "yuv420p")
