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
