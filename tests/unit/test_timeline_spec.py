"""Timelines read from text and files (DESIGN.md sections 4 and 4b): parsing, files, errors."""

from __future__ import annotations

import json

import pytest
from anim_assets import channel, make_asset, make_clip, make_nodes

from skinrender.anim.timeline import Timeline, TimelineEntry
from skinrender.errors import AnimationNotFoundError, TimelineError
from skinrender.timeline_spec import load_timeline_file, parse_timeline, resolve_clip, timeline_from_option

NAMES = ["hip-hop", "rumba", "flair", "mixamo.com", "Armature|Walk", "Take 001", "pose@home", "dup", "dup"]
NODE = make_nodes([-1])


@pytest.fixture
def named_clips():
    return tuple(
        make_clip([channel(0, "translation", [0, 1 + i], [[0, 0, 0], [1, 0, 0]])], name, i)
        for i, name in enumerate(NAMES)
    )


# ---- parsing -------------------------------------------------------------------------------


def test_shorthand_parses_starts_and_blends(named_clips):
    tl = parse_timeline("hip-hop@0, rumba@3+0.5, flair@6+1", make_asset(NODE, named_clips, "dancer.glb"))
    assert tl == Timeline((TimelineEntry(0, 0.0), TimelineEntry(1, 3.0, 0.5), TimelineEntry(2, 6.0, 1.0)))


def test_single_name_is_a_one_entry_timeline_at_zero(named_clips):
    assert parse_timeline("rumba", make_asset(NODE, named_clips, "m.glb")) == Timeline((TimelineEntry(1, 0.0),))


def test_names_with_punctuation_spaces_at_signs_and_indices(named_clips):
    tl = parse_timeline(
        " Armature|Walk@1.5 ,mixamo.com@2+.25, Take 001 @ 3e0, #2@4", make_asset(NODE, named_clips, "m.glb")
    )
    got = [(e.clip, e.start, e.blend) for e in tl.entries]
    assert got == [(4, 1.5, 0.0), (3, 2.0, 0.25), (5, 3.0, 0.0), (2, 4.0, 0.0)]
    # 'home' is not a time and 'pose@home' is a clip name: the whole entry names the clip, at 0,
    # which is before the previous start.
    with pytest.raises(TimelineError, match="'pose@home'.*before the previous entry"):
        parse_timeline("rumba@1, pose@home", make_asset(NODE, named_clips, "m.glb"))
    assert parse_timeline("pose@home", make_asset(NODE, named_clips, "m.glb")).entries == (TimelineEntry(6, 0.0),)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("rumba@3, hip-hop@1", "before the previous entry"),
        ("rumba@3+-0.5", "blend must be 0 \\(a cut\\) or 1e-06 to"),
        ("rumba@soon", "'soon' is not START or START\\+BLEND"),
        ("rumba@1,, flair@2", "empty entry"),
        ("rumba@1,", "empty entry"),
        ("   ", "empty timeline"),
        ("@2", "missing the clip name"),
        ("rumba@1e999", "start must be a finite number"),
    ],
)
def test_shorthand_errors_quote_the_entry_and_show_the_grammar(named_clips, spec, message):
    with pytest.raises(TimelineError, match=message) as info:
        parse_timeline(spec, make_asset(NODE, named_clips, "m.glb"))
    assert "NAME[@START[+BLEND]]" in str(info.value)


def test_unknown_clip_lists_clips_and_suggests_the_closest(named_clips):
    with pytest.raises(AnimationNotFoundError) as info:
        parse_timeline("hip-hop@0, rhumba@2", make_asset(NODE, named_clips, "dancer.glb"))
    text = str(info.value)
    assert "'rhumba' not found in dancer.glb" in text
    assert "Did you mean 'rumba'?" in text
    assert "mixamo.com" in text


def test_resolve_by_index_and_out_of_range_index(named_clips):
    assert resolve_clip(named_clips, "#3", "m.glb").name == "mixamo.com"
    with pytest.raises(AnimationNotFoundError, match="'#9' not found"):
        resolve_clip(named_clips, "#9", "m.glb")


def test_duplicate_names_must_be_selected_by_index(named_clips):
    with pytest.raises(TimelineError, match="shared by clips #7, #8"):
        resolve_clip(named_clips, "dup", "m.glb")
    assert resolve_clip(named_clips, "#8", "m.glb").index == 8


# ---- files ---------------------------------------------------------------------------------

TOML = """
[[clip]]
anim = "hip-hop"
start = 0.0

[[clip]]
anim = "rumba"
start = 3
blend = 0.5
ease = "smoothstep"
clock = "restart"
speed = 1.5
"""
EXPECTED_FILE = Timeline((TimelineEntry(0, 0.0), TimelineEntry(1, 3.0, 0.5, "smoothstep", "restart", 1.5)))


def test_toml_and_json_files_give_the_same_timeline(tmp_path, named_clips):
    (tmp_path / "t.toml").write_text(TOML)
    (tmp_path / "t.json").write_text(
        json.dumps(
            {
                "clip": [
                    {"anim": "hip-hop", "start": 0},
                    {
                        "anim": "rumba",
                        "start": 3.0,
                        "blend": 0.5,
                        "ease": "smoothstep",
                        "clock": "restart",
                        "speed": 1.5,
                    },
                ]
            }
        )
    )
    assert load_timeline_file(str(tmp_path / "t.toml"), make_asset(NODE, named_clips, "m.glb")) == EXPECTED_FILE
    assert timeline_from_option(str(tmp_path / "t.json"), make_asset(NODE, named_clips, "m.glb")) == EXPECTED_FILE
    assert timeline_from_option("rumba", make_asset(NODE, named_clips, "m.glb")) == Timeline((TimelineEntry(1, 0.0),))


def test_start_defaults_to_zero_in_files(tmp_path, named_clips):
    """A one-clip file and a layer's only clip need no start (issue #23); the grammar says so."""
    (tmp_path / "t.toml").write_text(
        '[[clip]]\nanim = "rumba"\n[[layer]]\nmask = []\n[[layer.clip]]\nanim = "flair"\nblend = 0.5\n'
    )
    timeline = load_timeline_file(str(tmp_path / "t.toml"), make_asset(NODE, named_clips, "m.glb"))
    assert timeline.entries == (TimelineEntry(1, 0.0),)
    assert timeline.layers[0].entries == (TimelineEntry(2, 0.0, 0.5),)
    # A later entry may leave start out too when it blends in from the first.
    (tmp_path / "b.json").write_text(json.dumps({"clip": [{"anim": "rumba"}, {"anim": "flair", "blend": 2}]}))
    assert load_timeline_file(str(tmp_path / "b.json"), make_asset(NODE, named_clips, "m.glb")).entries == (
        TimelineEntry(1, 0.0),
        TimelineEntry(2, 0.0, 2.0),
    )


def test_the_grammar_says_start_defaults_to_zero(named_clips):
    with pytest.raises(TimelineError, match=r"START \(default 0\)(.|\n)*anim, start \(default 0\)"):
        parse_timeline("rumba@x", make_asset(NODE, named_clips, "m.glb"))


def test_shorthand_entries_without_start_must_not_hide_each_other(named_clips):
    with pytest.raises(TimelineError, match=r"'flair'.*no start given.*the previous entry, which then never plays"):
        parse_timeline("rumba, flair", make_asset(NODE, named_clips, "m.glb"))
    assert parse_timeline("rumba, flair@1", make_asset(NODE, named_clips, "m.glb")).entries[1].start == 1.0


@pytest.mark.parametrize(
    "clip_tables, message",
    [
        ([{"anim": "rumba", "start": 0, "fade": 1}], "unknown key\\(s\\) 'fade'"),
        (
            [{"anim": "rumba"}, {"anim": "flair"}],
            r"clip\[1\].*starts at 0 s \(no start given: 0 by default\), with the previous entry, which then never plays",
        ),
        (
            [{"anim": "rumba", "start": 2}, {"anim": "flair"}],
            r"clip\[1\].*starts at 0.0 s \(no start given: 0 by default\), before the previous entry \(2.0 s\)",
        ),
        ([{"anim": "rumba", "start": 0, "speed": 0}], "speed must be between 1e-06 and 1e\\+06"),
        ([{"anim": "rumba", "start": 0, "speed": float("nan")}], "speed must be a finite number"),
        ([{"anim": "rumba", "start": 0, "blend": -1}], "blend must be 0 \\(a cut\\) or 1e-06 to"),
        ([{"anim": "rumba", "start": "0"}], "start must be a number"),
        ([{"anim": "rumba", "start": True}], "start must be a number"),
        ([{"anim": "rumba", "start": 0, "ease": "bounce"}], "ease must be one of linear, smoothstep"),
        ([{"anim": "rumba", "start": 0, "clock": "local"}], "clock must be one of global, restart"),
        ([{"anim": 1, "start": 0}], "'anim' must be a clip name"),
        ([{"anim": "rumba", "start": 2}, {"anim": "flair", "start": 1}], "clip\\[1\\].*before the previous"),
        ([], "non-empty list"),
    ],
)
def test_file_errors(tmp_path, named_clips, clip_tables, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"clip": clip_tables}))
    with pytest.raises(TimelineError, match=message):
        load_timeline_file(str(path), make_asset(NODE, named_clips, "m.glb"))


def test_file_level_errors(tmp_path, named_clips):
    (tmp_path / "a.toml").write_text("[[clip]]\nanim = \n")
    with pytest.raises(TimelineError, match="not valid TOML"):
        load_timeline_file(str(tmp_path / "a.toml"), make_asset(NODE, named_clips, "m.glb"))
    (tmp_path / "b.json").write_text('{"clip": [], "extra": 1}')
    with pytest.raises(TimelineError, match="expected a list of 'clip' tables.*found \\['clip', 'extra'\\]"):
        load_timeline_file(str(tmp_path / "b.json"), make_asset(NODE, named_clips, "m.glb"))
    with pytest.raises(TimelineError, match="cannot read"):
        load_timeline_file(str(tmp_path / "missing.toml"), make_asset(NODE, named_clips, "m.glb"))
    with pytest.raises(TimelineError, match=r"must end in \.toml or \.json"):
        load_timeline_file(str(tmp_path / "t.yaml"), make_asset(NODE, named_clips, "m.glb"))
