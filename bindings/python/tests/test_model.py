"""Models built in code, from JSON text and from files; parameters."""

import json

import numpy as np
import pytest

import btr
from conftest import CHANNELS, DEMO_DOWN, DEMO_UP, RAMP, golden_cases, load_case, observations_of, two_ramps


def test_model_built_from_channels_and_demos(model):
    assert model.sensor_count == 1 and model.motor_count == 2
    assert model.sensor_names == ["distance"]
    assert model.motor_names == ["left", "right"]
    assert model.demo_count == 2
    assert [model.demo_length(i) for i in range(2)] == [20, 20]
    with pytest.raises(IndexError):
        model.demo_length(2)


def test_sensor_weights_are_the_library_s():
    channels = [btr.Channel.sensor("a", 0, 1, 0.1, weight=0.25), btr.Channel.sensor("b", 0, 1, 0.1, weight=0.0),
                btr.Channel.sensor("c", 0, 1, 0.1), btr.Channel.motor("m", -1, 1)]
    assert btr.Model(channels).sensor_weights == [0.25, 0.0, 1.0]
    text = json.dumps({"channels": [{"name": "x", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "weight": 3},
                                    {"name": "m", "kind": "motor", "min": 0, "max": 1}], "demos": []})
    assert btr.Model.from_json(text).sensor_weights == [3.0]


def test_replay_of_a_model_built_in_code_follows_the_matching_demo(model):
    replay = btr.Replay(model)
    for distance in RAMP[:12]:
        command = replay.step([distance])
    p = replay.trajectory_probabilities()
    assert p[1] > 0.99, p
    np.testing.assert_allclose(command, DEMO_UP[1][0], atol=0.02)
    demo, sample = replay.most_likely()
    assert demo == 1
    assert 8 <= sample <= 14


def test_model_built_in_code_equals_the_same_model_from_json(model):
    document = {
        "channels": [
            {"name": "distance", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.05},
            {"name": "left", "kind": "motor", "min": -1.0, "max": 1.0},
            {"name": "right", "kind": "motor", "min": -1.0, "max": 1.0},
        ],
        "demos": [
            {"sensors": DEMO_DOWN[0].tolist(), "motors": DEMO_DOWN[1].tolist()},
            {"sensors": DEMO_UP[0].tolist(), "motors": DEMO_UP[1].tolist()},
        ],
    }
    from_json = btr.Model.from_json(json.dumps(document))
    assert from_json.sensor_names == model.sensor_names
    assert from_json.motor_names == model.motor_names
    a, b = btr.Replay(model), btr.Replay(from_json)
    # The JSON parser may read a 17-digit decimal one ulp off, hence not exact equality.
    for distance in [0.9, 0.8, np.nan, 0.6, 0.55, 0.4]:
        np.testing.assert_allclose(a.step([distance]), b.step([distance]), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(a.trajectory_probabilities(), b.trajectory_probabilities(),
                                   rtol=1e-12, atol=1e-15)


def test_from_json_text_and_from_file_agree():
    path = golden_cases()[0]
    observations = observations_of(load_case(path))
    a = btr.Replay(btr.Model.from_file(str(path)))
    b = btr.Replay(btr.Model.from_json(path.read_text()))
    for obs in observations:
        np.testing.assert_array_equal(a.step(obs), b.step(obs))


def test_numeric_and_text_parameters():
    model = two_ramps()
    assert model.param("theta_tau") == pytest.approx(0.3)
    assert model.param("oversampling") == 3
    model.set_param("theta_tau", 0.5)
    model.set_param("oversampling", 2)
    model.set_param("end_steps", np.int64(4))
    model.set_param("observation_model", "cauchy")
    model.set_param("normalization", "none")
    assert model.param("theta_tau") == 0.5
    assert model.param("oversampling") == 2
    assert model.param("end_steps") == 4


def test_replays_keep_the_parameters_they_were_made_with():
    model, twin = two_ramps(), two_ramps()
    before = btr.Replay(model)
    model.set_param("theta_tau", 1.5)
    model.set_param("observation_model", "cauchy")
    after, reference = btr.Replay(model), btr.Replay(twin)
    differs = False
    for distance in [0.1, 0.3, 0.2, 0.6]:
        want = reference.step([distance])
        np.testing.assert_array_equal(before.step([distance]), want)
        differs |= not np.array_equal(after.step([distance]), want)
    assert differs, "changed parameters did not change the new replay"


def test_bad_parameters_are_rejected_and_change_nothing(model):
    with pytest.raises(btr.Error) as e:
        model.set_param("theta_taw", 1.0)
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "theta_taw" in str(e.value)
    with pytest.raises(btr.Error) as e:
        model.set_param("oversampling", 2.5)
    assert e.value.status == -2 and "oversampling" in str(e.value)
    with pytest.raises(btr.Error) as e:
        model.set_param("observation_model", "laplace")
    assert "observation_model" in str(e.value)
    with pytest.raises(btr.Error):
        model.set_param("alpha", True)
    with pytest.raises(btr.Error) as e:
        model.param("no_such_parameter")
    assert "no_such_parameter" in str(e.value)
    assert model.param("oversampling") == 3


def test_adding_a_demo_later_does_not_change_existing_replays(model):
    replay = btr.Replay(model)
    model.add_demo(DEMO_UP[0] * 0.5, DEMO_UP[1])
    assert model.demo_count == 3
    assert replay.demo_count == 2
    assert btr.Replay(model).demo_count == 3


def test_closed_model_refuses_use():
    model = two_ramps()
    with model:
        pass
    assert model.closed
    model.close()
    with pytest.raises(btr.Error) as e:
        model.demo_count
    assert e.value.status == btr.Status.ERROR_NULL_ARGUMENT
    with pytest.raises(btr.Error):
        btr.Replay(model)


def test_confined_loading_refuses_a_file_outside_the_demo_set_folder(tmp_path):
    outside = tmp_path / "outside.csv"
    outside.write_text("d,speed\n1.0,0.5\n0.5,0.2\n")
    folder = tmp_path / "set"
    folder.mkdir()
    (folder / "inside.csv").write_text("d,speed\n1.0,0.5\n0.5,0.2\n")
    channels = [{"name": "d", "kind": "sensor", "min": 0, "max": 2, "sigma": 0.1},
                {"name": "speed", "kind": "motor", "min": 0, "max": 1}]
    (folder / "demos.json").write_text(json.dumps({"channels": channels, "demos": [{"file": "inside.csv"}]}))
    (folder / "escape.json").write_text(json.dumps({"channels": channels, "demos": [{"file": "../outside.csv"}]}))

    assert btr.Model.from_file(folder / "demos.json", confined=True).demo_count == 1
    assert btr.Model.from_file(folder / "escape.json").demo_count == 1  # not confined: allowed
    with pytest.raises(btr.Error) as refused:
        btr.Model.from_file(folder / "escape.json", confined=True)
    assert refused.value.status == btr.Status.ERROR_IO
    assert "outside.csv" in str(refused.value)


def test_parameters_lists_every_parameter_a_model_takes_as_its_kind_says(model):
    listed = btr.parameters()
    assert list(listed)[0] == "theta_tau" and listed["theta_tau"] == "real"
    assert listed["oversampling"] == "integer" and listed["command_mode"] == "string"
    assert set(listed.values()) == {"real", "integer", "string"}
    for name, kind in listed.items():
        if kind == "string":
            with pytest.raises(btr.Error) as refused:
                model.param(name)
            assert refused.value.status == btr.Status.ERROR_INVALID_ARGUMENT
            with pytest.raises(btr.Error) as refused:
                model.set_param(name, "no-such-word")
            assert name in refused.value.message
        else:
            value = model.param(name)
            model.set_param(name, value)
            assert model.param(name) == value
            if kind == "integer":
                assert value == int(value)
                with pytest.raises(btr.Error):
                    model.set_param(name, value + 0.5)
