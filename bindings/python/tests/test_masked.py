"""numpy masked arrays and other array-likes whose data are not what they show: a
masked entry of an observation is a missing reading (NaN); in a demonstration, a
parameter, a channel's bound or an index it is refused, naming the entry; a masked
`out` is refused. The value under a mask is never read. Views (read-only, strided,
reversed, Fortran-ordered, broadcast, byte-swapped, subclasses) read as their values.
Cases are generated from fixed seeds over every accepted dtype."""

import numpy as np
import pytest

import btr
from test_errors import _state

SENSORS, MOTORS, SAMPLES = 3, 2, 12
NUMERIC = [np.float64, np.float32, np.float16, np.int8, np.int16, np.int32, np.int64,
           np.uint8, np.uint16, np.uint32, np.uint64]
DTYPES = NUMERIC + [object]
# What is put under a mask: values a reading could not be (inf is an error, -1 and 1e300
# are outside every range, "x" is no number), so that a value read from under a mask
# shows.
UNDER_THE_MASK = {"f": [np.inf, -np.inf, np.nan, -1.0], "i": [-1, 120], "u": [120], "O": ["x", np.inf, 1e300]}


def name(dtype) -> str:
    return np.dtype(dtype).name


def make_model() -> btr.Model:
    rng = np.random.default_rng(7)
    model = btr.Model([btr.Channel.sensor(f"s{k}", 0.0, 100.0, 5.0) for k in range(SENSORS)]
                      + [btr.Channel.motor(f"m{m}", -1.0, 1.0) for m in range(MOTORS)])
    for _ in range(3):
        model.add_demo(rng.uniform(0, 100, (SAMPLES, SENSORS)).round(), rng.uniform(-1, 1, (SAMPLES, MOTORS)))
    return model


@pytest.fixture(scope="module")
def model():
    with make_model() as m:
        yield m


def masks(rng, shape):
    """Nothing masked (nomask, an all-False mask), everything masked, random masks."""
    yield np.ma.nomask
    yield np.zeros(shape, dtype=bool)
    yield np.ones(shape, dtype=bool)
    for _ in range(6):
        yield rng.random(shape) < rng.uniform(0.1, 0.9)


def masked(values, mask, dtype, rng) -> np.ma.MaskedArray:
    """A masked array of `dtype` holding `values`, with junk under its mask."""
    data = np.array(values, dtype=dtype)
    junk = UNDER_THE_MASK[np.dtype(dtype).kind]
    if mask is not np.ma.nomask:
        for position in zip(*np.nonzero(mask)):
            data[position] = junk[rng.integers(len(junk))]
    return np.ma.array(data, mask=mask)


def as_missing(array: np.ma.MaskedArray) -> np.ndarray:
    """What the binding must see in an observation: the values, NaN where masked."""
    plain = np.array(np.ma.getdata(array), dtype=object)
    plain[np.ma.getmaskarray(array)] = np.nan
    return plain.astype(np.float64)


def first_masked(mask):
    """The index of the first masked entry, or None."""
    if mask is np.ma.nomask or not np.any(mask):
        return None
    return tuple(int(i) for i in np.argwhere(mask)[0])


def same_steps(model, observations, expected):
    """Stepping with each observation, by step and by step_into, is stepping with its
    expected plain form, state and all."""
    replay, into, want = btr.Replay(model), btr.Replay(model), btr.Replay(model)
    out = np.empty(MOTORS)
    for observation, plain in zip(observations, expected):
        command = want.step(plain)
        np.testing.assert_array_equal(replay.step(observation), command)
        into.step_into(observation, out)
        np.testing.assert_array_equal(out, command)
        assert _state(replay) == _state(want) == _state(into)


def values_of(rng, dtype, shape, low=0, high=100):
    """Random values in [low, high], whole numbers for integer and object dtypes."""
    values = rng.uniform(low, high, shape)
    return values.round() if np.dtype(dtype).kind in "iuO" else values


def snapshot(array: np.ma.MaskedArray):
    return np.ma.getdata(array).tobytes(), np.ma.getmaskarray(array).tolist()


@pytest.mark.parametrize("dtype", DTYPES, ids=name)
def test_masked_readings_are_missing_readings(model, dtype):
    rng = np.random.default_rng(sum(map(ord, name(dtype))))
    observations = [masked(values, mask, dtype, rng)
                    for values in values_of(rng, dtype, (8, SENSORS))
                    for mask in masks(rng, (SENSORS,))]
    before = [snapshot(o) for o in observations]
    same_steps(model, observations, [as_missing(o) for o in observations])
    # The caller's arrays are as they were: NaN goes into a copy.
    assert [snapshot(o) for o in observations] == before


def test_masked_entries_inside_lists_are_missing_readings(model):
    rng = np.random.default_rng(2)
    observations, expected = [], []
    for values in values_of(rng, np.float64, (20, SENSORS)):
        mask = rng.random(SENSORS) < 0.5
        array = masked(values, mask, np.float64, rng)
        forms = [list(array), tuple(array),
                 [np.ma.masked if m else v for v, m in zip(values, mask)],
                 [np.ma.array(v, mask=True) if m else v for v, m in zip(values, mask)],
                 np.array(list(array), dtype=object),
                 masked(values, mask, object, rng)]
        observations += forms
        expected += [as_missing(array)] * len(forms)
    same_steps(model, observations, expected)


def test_a_masked_observation_of_the_wrong_shape_is_a_size_mismatch(model):
    replay = btr.Replay(model)
    replay.step([10.0, 20.0, 30.0])
    before = _state(replay)
    for shape in [(SENSORS - 1,), (SENSORS + 1,), (1, SENSORS), (SENSORS, 1), (0,)]:
        for fill in (False, True):
            observation = np.ma.array(np.full(shape, 50.0), mask=np.full(shape, fill))
            with pytest.raises(btr.Error) as e:
                replay.step(observation)
            assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
    # A scalar is no observation, masked or not, whatever its dtype.
    for scalar in (np.ma.masked, np.ma.array(50.0, mask=True), np.ma.array(50.0), np.array(50.0),
                   np.array(50.0, np.float32), np.array(50, np.int64)):
        with pytest.raises(btr.Error) as e:
            replay.step(scalar)
        assert e.value.status == btr.Status.ERROR_SIZE_MISMATCH
        assert "one-dimensional" in str(e.value)
    assert _state(replay) == before


@pytest.mark.parametrize("dtype", DTYPES, ids=name)
def test_a_masked_entry_in_a_demonstration_is_refused_naming_it(dtype):
    rng = np.random.default_rng(3 + sum(map(ord, name(dtype))))
    unsigned = np.dtype(dtype).kind == "u"
    with make_model() as model:
        for trial in range(8):
            samples = int(rng.integers(2, 8))
            plain = [values_of(rng, dtype, (samples, SENSORS)),
                     values_of(rng, dtype, (samples, MOTORS), 0 if unsigned else -1, 1)]
            which = trial % 2  # the argument that carries the mask
            argument = ["sensors", "motors"][which]
            for mask in masks(rng, plain[which].shape):
                arrays = list(plain)
                arrays[which] = masked(plain[which], mask, dtype, rng)
                count = model.demo_count
                where = first_masked(mask)
                if where is None:
                    model.add_demo(*arrays)  # nothing masked: the data are the demonstration
                    assert model.demo_count == count + 1
                    continue
                rows = list(arrays)
                rows[which] = list(arrays[which])  # a list of masked rows
                for form in (arrays, rows):
                    with pytest.raises(btr.Error) as e:
                        model.add_demo(*form)
                    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
                    assert f"Model.add_demo: {argument}[{where[0]}][{where[1]}] is masked" in str(e.value)
                    assert model.demo_count == count


def test_a_demonstration_with_nothing_masked_is_its_data():
    rng = np.random.default_rng(4)
    sensors = rng.uniform(0, 100, (SAMPLES, SENSORS))
    motors = rng.uniform(-1, 1, (SAMPLES, MOTORS))
    with make_model() as plain, make_model() as from_masked:
        plain.add_demo(sensors, motors)
        from_masked.add_demo(np.ma.array(sensors), np.ma.array(motors, mask=np.zeros_like(motors, dtype=bool)))
        a, b = btr.Replay(plain), btr.Replay(from_masked)
        for observation in rng.uniform(0, 100, (20, SENSORS)):
            np.testing.assert_array_equal(a.step(observation), b.step(observation))


@pytest.mark.parametrize("mask", [np.ma.nomask, [False, False], [True, False], [True, True]],
                         ids=["nomask", "none", "some", "all"])
def test_a_masked_out_is_refused_before_the_step(model, mask):
    replay = btr.Replay(model)
    replay.step([10.0, 20.0, 30.0])
    before = _state(replay)
    out = np.ma.array(np.zeros(MOTORS), mask=mask)
    with pytest.raises(btr.Error) as e:
        replay.step_into([40.0, 50.0, 60.0], out)
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "out is a masked array" in str(e.value)
    assert _state(replay) == before
    np.testing.assert_array_equal(out.data, 0.0)


@pytest.mark.parametrize("scalar", [np.ma.masked, np.ma.array(0.5, mask=True), np.ma.array(1, mask=True),
                                    np.ma.array(0, dtype=np.uint8, mask=True)],
                         ids=["masked", "float", "int", "uint8"])
def test_masked_scalars_are_refused_where_a_value_is_needed(model, scalar):
    before = model.param("alpha")
    with pytest.raises(btr.Error) as e:
        model.set_param("alpha", scalar)
    assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT and "masked" in str(e.value)
    assert model.param("alpha") == before
    for make in (lambda: btr.Channel.sensor("d", scalar, 1.0, 0.1), lambda: btr.Channel.sensor("d", 0.0, 1.0, scalar),
                 lambda: btr.Channel.sensor("d", 0.0, 1.0, 0.1, weight=scalar),
                 lambda: btr.Channel.motor("v", -1.0, scalar)):
        with pytest.raises(btr.Error) as e:
            make()
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT and "is masked" in str(e.value)
    # operator.index gives the value under the mask of a 0-d integer masked array.
    replay = btr.Replay(model)
    for call in (model.demo_length, replay.demo_length, replay.time_distribution):
        with pytest.raises(btr.Error) as e:
            call(scalar)
        assert e.value.status == btr.Status.ERROR_INVALID_ARGUMENT and "demo is masked" in str(e.value)
    assert model.demo_length(np.ma.array(1)) == model.demo_length(1)  # unmasked: its value


class Tagged(np.ndarray):
    """An ndarray subclass that adds nothing."""


class MaskedTagged(np.ma.MaskedArray):
    """A numpy.ma subclass: its masked entries are masked entries too."""


def views(values):
    """`values` (2-D, float64) through views whose memory is not a plain C array."""
    readonly = values.copy()
    readonly.flags.writeable = False
    wide = np.zeros((values.shape[0], 2 * values.shape[1]))
    wide[:, ::2] = values
    return {
        "read-only": readonly,
        "strided": wide[:, ::2],
        "reversed": values[::-1, ::-1],
        "fortran": np.asfortranarray(values),
        "big-endian": values.astype(">f8"),
        "subclass": values.view(Tagged),
        "masked subclass, nothing masked": np.ma.array(values).view(MaskedTagged),
        "broadcast": np.broadcast_to(values[:1], values.shape),
    }


def test_views_read_as_their_values(model):
    rng = np.random.default_rng(5)
    observations, expected = [], []
    for values in [rng.uniform(0, 100, (6, SENSORS)) for _ in range(4)]:
        for view in views(values).values():
            for row in range(values.shape[0]):
                observations.append(view[row])
                expected.append(np.array(np.ma.getdata(view[row]), dtype=np.float64))
    same_steps(model, observations, expected)


@pytest.mark.parametrize("kind", list(views(np.zeros((1, 1)))))
def test_demonstrations_from_views_are_their_values(kind):
    rng = np.random.default_rng(6)
    sensors = views(rng.uniform(0, 100, (SAMPLES, SENSORS)))[kind]
    motors = views(rng.uniform(-1, 1, (SAMPLES, MOTORS)))[kind]
    probe = rng.uniform(0, 100, (10, SENSORS))
    with make_model() as reference, make_model() as model:
        reference.add_demo(np.array(np.ma.getdata(sensors)), np.array(np.ma.getdata(motors)))
        model.add_demo(sensors, motors)
        want, got = btr.Replay(reference), btr.Replay(model)
        for observation in probe:
            np.testing.assert_array_equal(got.step(observation), want.step(observation))


def test_a_masked_subclass_masks_like_numpy_ma(model):
    observation = np.ma.array([10.0, np.inf, 30.0], mask=[False, True, False]).view(MaskedTagged)
    assert observation.mask.tolist() == [False, True, False]
    same_steps(model, [observation], [np.array([10.0, np.nan, 30.0])])
    sensors = np.ma.array(np.zeros((2, SENSORS)), mask=[[0, 0, 1], [0, 0, 0]]).view(MaskedTagged)
    with make_model() as other, pytest.raises(btr.Error) as e:
        other.add_demo(sensors, np.zeros((2, MOTORS)))
    assert "sensors[0][2] is masked" in str(e.value)


def test_a_strided_out_receives_the_command_and_nothing_else(model):
    rng = np.random.default_rng(8)
    buffer = np.full(3 * MOTORS, 7.0)
    out = buffer[::3]
    replay, twin = btr.Replay(model), btr.Replay(model)
    for observation in rng.uniform(0, 100, (10, SENSORS)):
        replay.step_into(observation, out)
        np.testing.assert_array_equal(out, twin.step(observation))
        np.testing.assert_array_equal(np.delete(buffer, np.arange(0, 3 * MOTORS, 3)), 7.0)
    before = _state(replay)
    with pytest.raises(btr.Error) as e:
        replay.step_into([1.0, 2.0, 3.0], np.broadcast_to(np.zeros(1), (MOTORS,)))
    assert "read-only" in str(e.value)
    assert _state(replay) == before
