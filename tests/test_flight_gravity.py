"""Gravity in flight: the centre of mass of a body off the ground follows a parabola of curvature -g/2, so a
clip played faster makes its jumps fall faster than g. The flights, the check over them, its file format,
and the shipped models on a real jumping clip played 1.5 times faster."""
from __future__ import annotations

import numpy as np
import pytest

from bench.unseen_kinds import played_faster
from naturalness_addon import ensemble, scoring
from naturalness_addon.core import kinematics
from naturalness_addon.features import ballistics
from naturalness_addon.features import groups as fgroups
from naturalness_addon.models import FlightGravity, ModelFormatError, ModelInputError, load_model

from .conftest import load_trial, saved_arrays

RATE = 30.0


def _jumps(gravity_g=1.0, n=240, takeoff_speed=3.0, starts=(40, 140)):
    """Ground rows (T, 2) of a body standing (centre of mass at 1 m, feet on the ground) that jumps off at
    ``starts``: during each flight the centre of mass and the feet rise and fall on one parabola."""
    rows = np.zeros((n, 2))
    rows[:, 0] = 1.0
    duration = 2 * takeoff_speed / (gravity_g * ballistics.G)
    for s in starts:
        t = np.arange(int(duration * RATE) + 1) / RATE
        lift = takeoff_speed * t - 0.5 * gravity_g * ballistics.G * t ** 2
        k = np.arange(s, min(s + len(t), n))
        rows[k, 0] += lift[: len(k)]
        rows[k, 1] = lift[: len(k)]
    return rows


def test_a_flight_falls_with_the_gravity_it_was_made_with():
    found = ballistics.flights(_jumps(), RATE)
    assert len(found) == 2
    for a, b, g in found:
        assert g == pytest.approx(1.0, rel=1e-9)  # the rows lie on the parabola exactly
        assert b - a >= 4
    faster = ballistics.flights(_jumps(gravity_g=1.5 ** 2), RATE)  # the same jump played 1.5 times faster
    assert [round(g, 6) for *_, g in faster] == [2.25, 2.25]


def test_feet_up_without_an_arc_a_cut_flight_or_a_long_one_are_not_flights():
    sitting = np.column_stack([np.full(120, 0.6), np.r_[np.zeros(30), np.full(30, 0.3), np.zeros(60)]])
    assert ballistics.flights(sitting, RATE) == []  # feet up, the body does not rise and fall
    cut = _jumps(starts=(225,))  # still in the air when the clip ends: its landing is unknown
    assert ballistics.flights(cut, RATE) == []
    floating = _jumps(gravity_g=0.1, n=400, takeoff_speed=1.0, starts=(20,))  # 2 s in the air
    assert ballistics.flights(floating, RATE) == []
    with pytest.raises(ballistics.BallisticsError, match=r"\(T, 2\)"):
        ballistics.flights(np.zeros(10), RATE)


def test_flight_statistics_are_the_strongest_flight_inside_each_window():
    rows = _jumps(gravity_g=2.0, starts=(40, 150))
    stats = ballistics.flight_statistics(rows, [0, 30, 120, 180], 60)[:, 0]
    assert stats[0] == pytest.approx(np.log(2.0)) and stats[2] == pytest.approx(np.log(2.0))
    assert np.isnan(stats[1]) or stats[1] == pytest.approx(np.log(2.0))
    assert np.isnan(stats[3])  # after the last flight


def test_ground_rows_put_the_feet_on_the_ground_and_the_centre_of_mass_at_hip_height(cmu_dir):
    skeleton, motion = load_trial("02_01")  # a walk
    rows = ballistics.ground_rows(kinematics.forward_kinematics(skeleton, motion, units="m"))
    assert rows.shape == (motion.n_frames, 2)
    assert np.percentile(rows[:, 1], ballistics.GROUND_PERCENTILE) == pytest.approx(0.0, abs=1e-9)
    assert 0.7 < np.median(rows[:, 0]) < 1.2  # metres: a standing adult's centre of mass
    assert ballistics.flights(rows[::4], RATE) == []  # walking never leaves the ground


def test_the_check_passes_gravity_and_fails_a_faster_fall_by_the_documented_amount():
    model = FlightGravity().fit([_jumps()])
    assert model.n_flights_ == 2 and model.strongest_ == pytest.approx(1.0)
    np.testing.assert_array_equal(model.score_windows(_jumps(), 60, 15), 0.0)
    doubled = model.score_windows(_jumps(gravity_g=2.0, starts=(40, 150)), 60, 60)
    expected = -0.5 * (np.log(2.0 / model.tolerance) / model.scale) ** 2
    assert doubled[0] == pytest.approx(expected) and expected < -6
    assert model.min_spread == 1.0


def test_the_check_round_trips_and_refuses_junk():
    model = FlightGravity().fit([_jumps()])
    arrays = saved_arrays(model)
    again = load_model(arrays)
    rows = _jumps(gravity_g=3.0, starts=(40, 150))
    np.testing.assert_array_equal(again.score_windows(rows, 60, 15), model.score_windows(rows, 60, 15))
    assert again.n_flights_ == 2 and again.tolerance == model.tolerance
    with pytest.raises(ModelFormatError, match="tolerance"):
        load_model(dict(arrays, tolerance=np.array(-1.0)))
    with pytest.raises(ModelFormatError, match="strongest"):
        load_model({k: v for k, v in arrays.items() if k != "strongest"})
    with pytest.raises(ModelInputError, match="2 columns"):
        FlightGravity().fit([np.zeros((60, 1))])
    with pytest.raises(ModelInputError, match="scale and rate > 0"):
        FlightGravity(scale=0.0).fit([_jumps()])


def test_the_flight_group_reads_the_ground_rows_and_names_the_whole_body():
    assert fgroups.row_columns(fgroups.FLIGHT_GROUP) == (4, 5) and fgroups.width(fgroups.FLIGHT_GROUP) == 2
    assert fgroups.group_level(fgroups.FLIGHT_GROUP) == 2 and "root" in fgroups.BONES[fgroups.FLIGHT_GROUP]
    assert fgroups.FLIGHT_GROUP in ensemble.METHODS["dynamics"][1]


def test_shipped_dynamics_pass_real_jumps_and_flag_them_played_faster(cmu_dir):
    skeleton, motion = load_trial("49_02")  # jump up and down, hop on one foot: a test subject
    method = scoring.load_method("dynamics")
    natural = scoring.score_motion(method, skeleton, motion)
    assert natural.models[fgroups.FLIGHT_GROUP] == pytest.approx(0.0, abs=1e-9), natural.models
    result = scoring.score_motion(method, skeleton, played_faster(motion, 1.5, None))
    assert not result.natural and min(result.models, key=result.models.get) == fgroups.FLIGHT_GROUP
    assert result.models[fgroups.FLIGHT_GROUP] < method.threshold
