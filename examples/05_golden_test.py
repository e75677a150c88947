"""A golden-image test of one frame: run with `pytest examples/05_golden_test.py --golden-update`
once to write the baseline, then `pytest examples/05_golden_test.py` compares against it."""

import skinrender


def test_rumba_frame_matches_its_golden(golden):
    image = skinrender.render_frame(anim="rumba", time=1.0, size=(128, 128), shade="unlit", msaa=0)
    golden.check(image, "rumba_1s")
