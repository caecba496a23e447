"""Memory and counts from Python as from C: beyond the caps (max_channels,
max_samples_per_demo, max_total_samples, max_demos) a model refuses with btr.Error
naming the cap and changes nothing; under a lowered address-space limit (RLIMIT_AS, in
a child interpreter) a replay or a demonstration that cannot fit is a btr.Error naming
what could not be allocated, and the interpreter goes on, with nothing on stderr."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import btr

resource = pytest.importorskip("resource")


def channels(sensors):
    return [btr.Channel.sensor(f"s{k}", 0.0, 1.0, 0.1) for k in range(sensors)] + [btr.Channel.motor("v", -1.0, 1.0)]


def test_channels_beyond_max_channels_are_refused():
    btr.Model(channels(1023)).close()
    with pytest.raises(btr.Error) as refused:
        btr.Model(channels(1024))
    assert refused.value.status == btr.Status.ERROR_INVALID_ARGUMENT
    assert "max_channels = 1024" in refused.value.message


@pytest.mark.parametrize("samples", [1_000_001, 2_000_000])
def test_a_demonstration_beyond_max_samples_per_demo_is_refused(samples):
    with btr.Model(channels(1)) as model:
        with pytest.raises(btr.Error) as refused:
            model.add_demo(np.zeros((samples, 1)), np.zeros((samples, 1)))
        assert refused.value.status == btr.Status.ERROR_INVALID_ARGUMENT
        assert "max_samples_per_demo = 1000000" in refused.value.message
        assert model.demo_count == 0
        model.add_demo(np.zeros((1_000_000, 1)), np.zeros((1_000_000, 1)))
        assert model.demo_count == 1


def test_demonstrations_beyond_max_total_samples_are_refused():
    with btr.Model(channels(1)) as model:
        block = np.zeros((1_000_000, 1))
        for _ in range(20):
            model.add_demo(block, block)
        with pytest.raises(btr.Error) as refused:
            model.add_demo(np.zeros((2, 1)), np.zeros((2, 1)))
        assert "max_total_samples = 20000000" in refused.value.message
        assert model.demo_count == 20


CHILD = textwrap.dedent("""
    import resource, sys
    import numpy as np
    import btr

    def vm_size():
        for line in open("/proc/self/status"):
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024

    def leave_room(room):
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        limit = vm_size() + room if room is not None else hard
        resource.setrlimit(resource.RLIMIT_AS, (limit if hard == resource.RLIM_INFINITY else min(limit, hard), hard))

    channels = [btr.Channel.sensor(f"s{k}", 0.0, 1.0, 0.1) for k in range(16)] + [btr.Channel.motor("v", -1.0, 1.0)]
    model = btr.Model(channels)
    sensors = np.full((1_000_000, 16), 0.5)
    motors = np.zeros((1_000_000, 1))
    # 128 MB to copy into the model, 16 MB of room
    leave_room(16 << 20)
    try:
        model.add_demo(sensors, motors)
        sys.exit("a demonstration that cannot fit was added")
    except btr.Error as e:
        assert e.status == btr.Status.ERROR_INVALID_ARGUMENT, e
        assert "cannot allocate" in e.message and "recorded sensor values" in e.message, e
    assert model.demo_count == 0
    leave_room(None)
    model.add_demo(sensors, motors)
    # 10^6 samples at oversampling 30: 240 MB of cells, 64 MB of room
    model.set_param("oversampling", 30)
    leave_room(64 << 20)
    try:
        btr.Replay(model)
        sys.exit("a replay that cannot fit was made")
    except btr.Error as e:
        assert e.status == btr.Status.ERROR_INVALID_ARGUMENT, e
        assert "cannot allocate" in e.message and "the replay" in e.message, e
    leave_room(None)
    model.set_param("oversampling", 3)
    with btr.Replay(model) as replay:
        replay.step([0.5] * 16)
    print("child passed")
""")


def test_memory_that_cannot_be_had_is_an_error():
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join(sys.path)
    done = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=environment,
                          timeout=600)
    assert done.returncode == 0 and "child passed" in done.stdout, (done.returncode, done.stdout, done.stderr)
    assert done.stderr == "", done.stderr
