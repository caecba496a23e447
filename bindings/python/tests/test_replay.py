"""Stepping, state queries, reset and lifetime of replays."""

import gc
import math

import numpy as np
import pytest

import btr
from conftest import CHANNELS, DEMO_DOWN, RAMP, two_ramps


def test_replay_outlives_its_model():
    reference = btr.Replay(two_ramps())
    model = two_ramps()
    replay = btr.Replay(model)
    model.close()
    del model
    gc.collect()
    for distance in RAMP:
        np.testing.assert_array_equal(replay.step([distance]), reference.step([distance]))
    assert replay.demo_count == 2
    assert replay.finished and reference.finished


def test_reset_returns_to_the_initial_state(model):
    replay = btr.Replay(model)
    initial = replay.trajectory_probabilities()
    np.testing.assert_allclose(initial, [0.5, 0.5])
    first = [replay.step([d]) for d in RAMP[:8]]
    assert replay.step_count == 8
    replay.reset()
    assert replay.step_count == 0
    np.testing.assert_array_equal(replay.trajectory_probabilities(), initial)
    again = [replay.step([d]) for d in RAMP[:8]]
    np.testing.assert_array_equal(first, again)


def test_time_distributions_sum_to_one(model):
    replay = btr.Replay(model)
    for steps in range(6):
        for demo in range(replay.demo_count):
            p = replay.time_distribution(demo)
            assert p.shape == (replay.demo_length(demo),)
            assert p.min() >= 0.0
            assert p.sum() == pytest.approx(1.0, abs=1e-12)
        replay.step([0.7 - 0.1 * steps])
    with pytest.raises(IndexError):
        replay.time_distribution(2)


def test_most_likely_demo_has_the_largest_probability(model):
    replay = btr.Replay(model)
    for distance in [0.95, 0.9, 0.85]:
        replay.step([distance])
    p = replay.trajectory_probabilities()
    demo, sample = replay.most_likely()
    assert demo == int(np.argmax(p)) == 0
    assert 0 <= sample < replay.demo_length(demo)


def test_replay_finishes_at_the_end_of_the_demonstration(model):
    replay = btr.Replay(model)
    assert not replay.finished
    states = []
    for distance in RAMP:
        replay.step([distance])
        states.append(replay.finished)
    assert not states[0] and states[-1]
    assert replay.end_probability > model.param("end_probability")


def test_step_into_matches_step(model):
    a, b = btr.Replay(model), btr.Replay(model)
    out = np.empty(b.motor_count)
    for distance in RAMP:
        command = a.step(np.array([distance]))
        finished = b.step_into(np.array([distance]), out)
        np.testing.assert_array_equal(out, command)
        assert finished == a.finished == b.finished
    with pytest.raises(btr.Error) as e:
        b.step_into([0.5], np.empty(3))
    assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
    assert b.step_count == len(RAMP)


def test_step_returns_a_new_array_every_time(model):
    replay, twin = btr.Replay(model), btr.Replay(model)
    first = replay.step([0.1])
    twin.step([0.1])
    first[:] = 99.0
    second = replay.step([0.15])
    np.testing.assert_array_equal(first, 99.0)
    np.testing.assert_array_equal(second, twin.step([0.15]))


def test_none_and_nan_are_missing_readings(model):
    a, b = btr.Replay(model), btr.Replay(model)
    a.step([0.2])
    b.step([0.2])
    np.testing.assert_array_equal(a.step([None]), b.step([math.nan]))
    np.testing.assert_array_equal(a.trajectory_probabilities(), b.trajectory_probabilities())


def test_all_missing_observation_is_a_pure_time_update(model):
    model.set_param("theta_i", 0.0)  # no jumps: only the time transition acts
    replay = btr.Replay(model)
    replay.step([0.3])
    before = replay.trajectory_probabilities()
    replay.step([math.nan])
    np.testing.assert_allclose(replay.trajectory_probabilities(), before, rtol=1e-12)
    assert replay.step_count == 2


def test_closed_replay_refuses_use(model):
    with btr.Replay(model) as replay:
        replay.step([0.5])
    assert replay.closed
    with pytest.raises(btr.Error) as e:
        replay.step([0.5])
    assert e.value.status == btr.Status.ERROR_NULL_ARGUMENT
    replay.close()


def test_surprise_and_lost_detector():
    """SPEC §15, §16: the surprise of each step, the detector off without a threshold,
    on with one; untouched by a failed step and a step without readings; reset."""
    with two_ramps() as model:
        assert model.param("lost_threshold") is None
        model.set_param("lost_window", 2)
        plain = btr.Replay(model)
        model.set_param("lost_threshold", 3.0)
        assert model.param("lost_threshold") == 3.0
        with pytest.raises(btr.Error) as error:
            model.set_param("lost_threshold", math.inf)
        assert "lost_threshold" in str(error.value)
        with pytest.raises(btr.Error):
            model.set_param("theta_tau", None)
        watched = btr.Replay(model)
        model.set_param("lost_threshold", None)
        assert model.param("lost_threshold") is None
    assert watched.surprise == 0.0 and not watched.lost and watched.lost_statistic == 0.0
    for distance in RAMP[::-1][:6]:
        watched.step([distance])
        plain.step([distance])
        assert watched.surprise < 0.0  # a density above 1: well explained
        assert watched.surprise == plain.surprise
        assert not watched.lost
    # A distance the run cannot have reached: halfway back up at once.
    for _ in range(2):
        watched.step([0.0])
        plain.step([0.0])
        assert watched.surprise > 3.0
    assert watched.lost and not plain.lost
    assert watched.lost_statistic == plain.lost_statistic > 3.0
    before = (watched.surprise, watched.lost_statistic, watched.lost)
    with pytest.raises(btr.Error):
        watched.step([math.inf])
    assert (watched.surprise, watched.lost_statistic, watched.lost) == before
    watched.step([math.nan])
    assert watched.surprise == 0.0
    assert (watched.lost_statistic, watched.lost) == before[1:]
    assert "lost=True" in repr(watched)
    watched.reset()
    assert watched.surprise == 0.0 and not watched.lost and watched.lost_statistic == 0.0


def test_calibrate():
    """SPEC §17: calibrate sets lost_threshold from held-out demonstrations (the same for
    every thread count), a demonstration's own run stays tracking and a reading none shows
    is found lost; a set that cannot be calibrated raises and changes nothing."""
    with btr.Model(CHANNELS) as model:
        for speed in (1.0, 0.9, 1.1, 0.95, 1.05):
            distance = np.minimum(RAMP * speed, 1.0)
            model.add_demo(distance[:, None], np.column_stack([distance, -distance]))
        model.set_param("lost_window", 30)
        with pytest.raises(btr.Error) as error:
            model.calibrate()
        assert error.value.status == btr.Status.ERROR_NO_DEMONSTRATIONS
        assert "window" in str(error.value)
        assert model.param("lost_threshold") is None
        for bad in (-1, 2**64, 1.5, "2", None):
            with pytest.raises((btr.Error, TypeError)):
                model.calibrate(bad)
        assert model.param("lost_threshold") is None
        model.set_param("lost_window", 3)
        h = model.calibrate(1)
        assert math.isfinite(h) and model.param("lost_threshold") == h
        assert model.calibrate(3) == h
        replay = btr.Replay(model)
        for distance in RAMP[:12]:
            replay.step([distance])
            assert not replay.lost
        for _ in range(4):
            replay.step([1.0])
        assert replay.lost
    with btr.Model(CHANNELS) as one:
        one.add_demo(*DEMO_DOWN)
        with pytest.raises(btr.Error) as error:
            one.calibrate()
        assert error.value.status == btr.Status.ERROR_NO_DEMONSTRATIONS
