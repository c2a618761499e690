from naturalness_addon.colours import RED, YELLOW, flag_colour, flagged_bone_colours


def test_red_at_threshold_yellow_at_worst_and_monotonic():
    assert flag_colour(-2.0, -2.0, -10.0) == RED
    assert flag_colour(-10.0, -2.0, -10.0) == YELLOW
    greens = [flag_colour(s, -2.0, -10.0)[1] for s in (-2, -4, -6, -8, -10)]
    assert greens == sorted(greens) and greens[0] < greens[-1]


def test_flagged_bone_colours_uses_the_worst_flagged_bone():
    colours = flagged_bone_colours([{"bone": "ltibia", "score": -9.0}, {"bone": "rradius", "score": -3.0}], -3.0)
    assert colours["ltibia"] == YELLOW and colours["rradius"] == RED
    assert flagged_bone_colours([], -3.0) == {}


def test_a_range_shorter_than_its_windows_is_coloured_by_the_flagged_windows_behind_it():
    from types import SimpleNamespace

    import numpy as np

    from naturalness_addon.colours import result_bone_colours

    spans = np.array([[1, 240], [61, 300], [121, 360], [181, 420]])
    result = SimpleNamespace(
        flagged_bones=[], threshold=-5.0, window_threshold=-2.0, window_spans=spans,
        # lradius' own model: -6 in the second window, -4 in the third; the first and last are not flagged
        window_scores={"lradius": np.array([0.0, -6.0, -4.0, -1.0]), "rtibia": np.array([0.5, -2.5, -1.0, 0.0])},
        windows=[{"start": 150, "end": 260, "score": -6.0, "bones": ["lradius", "rtibia"]}])
    got = result_bone_colours(result)
    # lradius at its worst flagged window (-6, the worst: yellow), rtibia at -2.5 (just past the threshold)
    assert got["lradius"] == flagged_bone_colours([{"bone": "lradius", "score": -6.0},
                                                   {"bone": "rtibia", "score": -2.5}], -2.0)["lradius"]
    assert got["lradius"] == YELLOW
    assert got["rtibia"] == flag_colour(-2.5, -2.0, -6.0)
    assert got["rtibia"] != RED and got["rtibia"] != YELLOW
