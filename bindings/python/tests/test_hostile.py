"""Hostile use of the binding: closing a replay while another thread steps it, a bad
`out` buffer, NUL characters in paths and strings, values that are not real numbers.
Every failure is a btr.Error (or TypeError for a wrong kind of argument) raised
before the library is called, so a failed call changes nothing."""

import fractions
import json
import threading
import time

import numpy as np
import pytest

import btr
from conftest import CHANNELS, DEMO_UP
from test_errors import _state


def test_close_while_another_thread_steps_never_crashes(model):
    """close() waits for a step in flight; afterwards every call is a clean error."""
    observation = np.array([0.4])
    deadline = time.monotonic() + 3.0
    rounds = 0
    while time.monotonic() < deadline:
        replay = btr.Replay(model)
        outcome = []

        def stepper():
            try:
                while True:
                    replay.step(observation)
                    replay.trajectory_probabilities()
            except btr.Error as e:  # used after close()
                outcome.append(e.status)

        thread = threading.Thread(target=stepper)
        thread.start()
        time.sleep(0.0005 * (rounds % 5))
        replay.close()
        thread.join(5.0)
        assert not thread.is_alive()
        assert outcome == [btr.Status.ERROR_NULL_ARGUMENT]
        rounds += 1
    assert rounds > 20
    with pytest.raises(btr.Error) as e:
        replay.step(observation)
    assert e.value.status == btr.Status.ERROR_NULL_ARGUMENT


def test_close_from_two_threads_at_once(model):
    for _ in range(200):
        replay = btr.Replay(model)
        threads = [threading.Thread(target=replay.close) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert replay.closed


def test_model_closed_while_replays_are_made_from_it():
    model = btr.Model(CHANNELS)
    model.add_demo(*DEMO_UP)
    made, errors = [], []

    def maker():
        try:
            while True:
                made.append(btr.Replay(model))
        except btr.Error as e:
            errors.append(e.status)

    thread = threading.Thread(target=maker)
    thread.start()
    time.sleep(0.05)
    model.close()
    thread.join(5.0)
    assert errors == [btr.Status.ERROR_NULL_ARGUMENT]
    assert made and made[-1].step([0.5]).shape == (2,)


@pytest.mark.parametrize("out", [
    np.zeros(2)[::1].copy(),  # made read-only below
    np.zeros(2, dtype=np.int64),
    np.zeros(2, dtype=np.int32),
    np.zeros(2, dtype=bool),
])
def test_bad_out_is_refused_before_the_step(model, out):
    if out.dtype == np.float64:
        out.flags.writeable = False
    replay = btr.Replay(model)
    replay.step([0.3])
    before = _state(replay)
    with pytest.raises(btr.Error) as e:
        replay.step_into([0.4], out)
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "out" in str(e.value)
    assert _state(replay) == before


def _every_dtype():
    """One dtype of each numpy type code (bool, ints, floats, complex, datetimes,
    strings, objects, void), with both byte orders where they differ."""
    seen = {}
    for code in np.typecodes["All"]:
        for dtype in (np.dtype(code), np.dtype(code).newbyteorder()):
            seen[dtype.str] = dtype
    return list(seen.values())


@pytest.mark.parametrize("dtype", _every_dtype(), ids=lambda d: d.str)
def test_out_of_every_dtype_is_refused_unless_a_real_float(model, dtype):
    """Only a real float out is written; every other kind (complex included, which
    numpy counts as the same kind as float64) is refused and the replay is unchanged."""
    replay, twin = btr.Replay(model), btr.Replay(model)
    before = _state(replay)
    out = np.zeros(2, dtype=dtype)
    if dtype.kind == "f":
        replay.step_into([0.4], out)
        np.testing.assert_array_equal(out, twin.step([0.4]).astype(dtype))
    else:
        with pytest.raises(btr.Error) as e:
            replay.step_into([0.4], out)
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
        assert "out" in str(e.value) and str(out.dtype) in str(e.value)
        assert _state(replay) == before


def test_float32_out_is_accepted(model):
    replay, twin = btr.Replay(model), btr.Replay(model)
    out = np.zeros(2, dtype=np.float32)
    replay.step_into([0.4], out)
    np.testing.assert_allclose(out, twin.step([0.4]), rtol=1e-6)


def test_nul_in_a_path_is_refused(tmp_path):
    good = tmp_path / "demos.json"
    document = {
        "channels": [{"name": "d", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                     {"name": "v", "kind": "motor", "min": -1, "max": 1}],
        "demos": [{"sensors": [[0.0], [0.5], [1.0]], "motors": [[0.1], [0.2], [0.3]]}],
    }
    good.write_text(json.dumps(document))
    assert btr.Model.from_file(good).demo_count == 1  # the file itself loads
    for path in (str(good) + "\0junk", str(good).encode() + b"\0junk"):
        with pytest.raises(btr.Error) as e:
            btr.Model.from_file(path)
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
        assert "NUL" in str(e.value)
    with pytest.raises(btr.Error) as e:
        btr.Model.from_json(json.dumps(document) + "\0junk")
    assert "NUL" in str(e.value)


def test_nul_in_names_and_string_parameters_is_refused(model):
    with pytest.raises(btr.Error) as e:
        model.set_param("normalization\0x", "per_step")
    assert "NUL" in str(e.value)
    with pytest.raises(btr.Error) as e:
        model.set_param("normalization", "per_step\0x")
    assert "NUL" in str(e.value)
    with pytest.raises(btr.Error):
        btr.Model([btr.Channel.sensor("d\0x", 0, 1, 0.1), btr.Channel.motor("v", -1, 1)])


@pytest.mark.parametrize("observation, what", [
    ([0.4 + 0.0j], "complex"),
    (np.array([0.4 + 1.0j]), "complex"),
    (["0.4"], "str"),
    (np.array(["0.4"]), "<U"),
    ([b"0.4"], "bytes"),
    ([True], "bool"),
    (np.array([True]), "bool"),
    ([np.bool_(False)], "bool"),
    ([10 ** 400], "float"),
    ([10 ** 5000], "bits"),
    ("0", "string"),
    ([object()], "object"),
])
def test_observation_values_must_be_real_numbers(model, observation, what):
    replay = btr.Replay(model)
    replay.step([0.3])
    before = _state(replay)
    with pytest.raises(btr.Error) as e:
        replay.step(observation)
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert what in str(e.value)
    assert _state(replay) == before
    with pytest.raises(btr.Error):
        replay.step_into(observation, np.zeros(2))
    assert _state(replay) == before


def test_real_numbers_of_every_kind_are_readings(model):
    want = btr.Replay(model).step([0.5])
    for observation in ([0.5], [1 / 2], [fractions.Fraction(1, 2)], [np.float32(0.5)], np.array([0.5], np.float32),
                        (0.5,), np.array([0.5], dtype=object)):
        np.testing.assert_allclose(btr.Replay(model).step(observation), want, rtol=1e-6)
    # None and NaN are missing readings.
    np.testing.assert_array_equal(btr.Replay(model).step([None]), btr.Replay(model).step([np.nan]))


def test_huge_integers_are_btr_errors_everywhere(model):
    for huge in (10 ** 400, -10 ** 400, 10 ** 5000):
        with pytest.raises(btr.Error) as e:
            model.set_param("theta_tau", huge)
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    with pytest.raises(btr.Error):
        btr.Channel.sensor("d", 0, 10 ** 400, 0.1)
    with pytest.raises(btr.Error):
        model.add_demo([[10 ** 400], [0.5]], [[0.0, 0.0], [0.0, 0.0]])
    assert model.demo_count == 2


def test_demonstrations_and_parameters_refuse_non_real_values(model):
    for sensors in ([["0.1"], ["0.2"]], [[True], [False]], [[0.1 + 1j], [0.2]], np.array([["a"], ["b"]])):
        with pytest.raises(btr.Error) as e:
            model.add_demo(sensors, [[0.0, 0.0], [0.0, 0.0]])
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert model.demo_count == 2
    for value in (True, 1j, b"0.3"):
        with pytest.raises(btr.Error):
            model.set_param("theta_tau", value)
    with pytest.raises(btr.Error):
        btr.Channel.sensor("d", "0", 1, 0.1)
    with pytest.raises(btr.Error):
        btr.Channel.motor("v", False, 1)


def test_size_mismatch_names_only_what_the_caller_passed(model):
    replay = btr.Replay(model)
    for call in (lambda: replay.step([0.4, 0.5]), lambda: replay.step_into([0.4, 0.5], np.zeros(2))):
        with pytest.raises(btr.Error) as e:
            call()
        message = str(e.value)
        assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
        assert "observation has 2 values" in message and "1 sensors (distance)" in message
        assert "motor" not in message
    assert replay.step_count == 0
