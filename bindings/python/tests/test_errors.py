"""Bad input: every failure is a btr.Error with the library's status and a message
saying what was wrong, and a failed call changes nothing."""

import math
import pickle

import numpy as np
import pytest

import btr
from conftest import CHANNELS, DEMO_UP, two_ramps


def test_missing_file_is_an_io_error_naming_the_file(tmp_path):
    path = tmp_path / "no-such-demos.json"
    with pytest.raises(btr.Error) as e:
        btr.Model.from_file(path)
    assert e.value.status == btr.Status.ERROR_IO == -4
    assert str(path) in str(e.value)


def test_malformed_file_is_a_parse_error_naming_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"channels": [')
    with pytest.raises(btr.Error) as e:
        btr.Model.from_file(str(path))
    assert e.value.status == btr.Status.ERROR_PARSE
    assert "broken.json" in e.value.message


def test_malformed_json_text_is_a_parse_error():
    with pytest.raises(btr.Error) as e:
        btr.Model.from_json('{"channels": 3}')
    assert e.value.status == btr.Status.ERROR_PARSE
    assert "channels" in str(e.value)


def _state(replay):
    return (
        replay.step_count,
        replay.end_probability,
        replay.trajectory_probabilities().tolist(),
        [replay.time_distribution(i).tolist() for i in range(replay.demo_count)],
    )


def test_wrong_observation_length_is_a_size_mismatch(model):
    replay = btr.Replay(model)
    replay.step([0.4])
    before = _state(replay)
    for observation in ([0.4, 0.5], [], np.zeros((1, 1))):
        with pytest.raises(btr.Error) as e:
            replay.step(observation)
        assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH == -3
        assert _state(replay) == before
    with pytest.raises(btr.Error) as e:
        replay.step([0.4, 0.5])
    assert "observation has 2 values" in str(e.value) and "motor" not in str(e.value)


@pytest.mark.parametrize("value", [math.inf, -math.inf])
def test_infinite_reading_is_invalid_and_changes_nothing(model, value):
    replay, twin = btr.Replay(model), btr.Replay(model)
    replay.step([0.3])
    twin.step([0.3])
    before = _state(replay)
    with pytest.raises(btr.Error) as e:
        replay.step([value])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT == -2
    assert "inf" in str(e.value).lower()
    assert _state(replay) == before
    np.testing.assert_array_equal(replay.step([0.35]), twin.step([0.35]))


def test_non_numeric_observation_is_invalid(model):
    replay = btr.Replay(model)
    with pytest.raises(btr.Error) as e:
        replay.step(["near"])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert replay.step_count == 0


def test_replay_of_a_model_without_demonstrations():
    model = btr.Model(CHANNELS)
    assert model.demo_count == 0
    with pytest.raises(btr.Error) as e:
        btr.Replay(model)
    assert e.value.status == btr.Status.ERROR_NO_DEMONSTRATIONS


def test_bad_demonstrations_are_rejected_and_change_nothing(model):
    with pytest.raises(btr.Error) as e:
        model.add_demo(DEMO_UP[0], DEMO_UP[1][:-1])
    assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
    with pytest.raises(btr.Error) as e:
        model.add_demo(np.hstack([DEMO_UP[0], DEMO_UP[0]]), DEMO_UP[1])
    assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
    with pytest.raises(btr.Error) as e:
        model.add_demo(DEMO_UP[0].ravel(), DEMO_UP[1])
    assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
    with pytest.raises(btr.Error) as e:
        model.add_demo([[0.1], [0.2, 0.3]], [[0.0, 0.0], [0.0, 0.0]])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    broken = DEMO_UP[0].copy()
    broken[5, 0] = math.nan
    with pytest.raises(btr.Error) as e:
        model.add_demo(broken, DEMO_UP[1])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "sample 5" in str(e.value) and "distance" in str(e.value)
    with pytest.raises(btr.Error) as e:
        model.add_demo(DEMO_UP[0][:1], DEMO_UP[1][:1])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "2 samples" in str(e.value)
    assert model.demo_count == 2


def test_bad_channels_are_rejected_naming_the_channel():
    with pytest.raises(btr.Error) as e:
        btr.Model([btr.Channel.sensor("lidar", 0.0, 1.0, 0.0), btr.Channel.motor("speed", -1, 1)])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "lidar" in str(e.value) and "sigma" in str(e.value)
    with pytest.raises(btr.Error) as e:
        btr.Model([btr.Channel.sensor("lidar", 1.0, 0.0, 0.1), btr.Channel.motor("speed", -1, 1)])
    assert "lidar" in str(e.value)
    with pytest.raises(btr.Error) as e:
        btr.Channel("lidar", "actuator", 0.0, 1.0)
    assert "actuator" in str(e.value)
    with pytest.raises(btr.Error) as e:
        btr.Model([btr.Channel.motor("speed", -1, 1)])
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT


def test_error_carries_status_and_message_and_pickles():
    try:
        btr.Model.from_file("/nonexistent/demos.json")
    except btr.Error as e:
        error = e
    assert isinstance(error, Exception)
    assert "btr.Error" in repr(error) and "ERROR_IO" in repr(error)
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.status, copy.message) == (error.status, error.message)
