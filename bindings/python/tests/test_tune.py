"""btr.score and btr.tune: a demo set whose best σ is known is recovered, the budget
and the choice of what to move are kept, the result does not depend on the threads,
and every refusal names what was wrong and changes nothing."""
import json
import math

import numpy as np
import pytest

import btr


def noisy_runs(noise: float, sigma: float, demos: int = 6, samples: int = 60, seed: int = 5) -> btr.Model:
    """Runs along one path that differ only by sensor noise of sd ``noise``: two sensors
    of one group ("ab"), one motor, both σ starting at ``sigma``."""
    rng = np.random.default_rng(seed)
    s = np.arange(samples) / samples * 2 * math.pi
    runs = []
    for _ in range(demos):
        sensors = np.column_stack([np.sin(s), np.cos(2 * s)]) + noise * rng.standard_normal((samples, 2))
        runs.append({"sensors": sensors.tolist(), "motors": np.sin(1.5 * s)[:, None].tolist()})
    document = {
        "channels": [
            {"name": "a", "kind": "sensor", "min": -1.5, "max": 1.5, "sigma": sigma, "group": "ab"},
            {"name": "b", "kind": "sensor", "min": -1.5, "max": 1.5, "sigma": sigma, "group": "ab"},
            {"name": "speed", "kind": "motor", "min": -1, "max": 1},
        ],
        "demos": runs,
    }
    return btr.Model.from_json(json.dumps(document))


def state(model: btr.Model):
    return [model.param(n) for n in ("theta_tau", "theta_i", "alpha")] + model.sigmas


@pytest.mark.parametrize("noise", [0.05, 0.2])
@pytest.mark.parametrize("start", [0.25, 4.0])
def test_a_known_noise_level_is_recovered(noise, start):
    # a replayed reading and the recorded one each carry the noise (their difference
    # has sd √2·noise): σ is chosen between the noise and 2.5 times it
    with noisy_runs(noise, start * noise) as model:
        before = btr.score(model)
        tuning = btr.tune(model, only="sigma", evaluations=40)
        assert tuning.sigmas[0] == tuning.sigmas[1] == model.sigmas[0]
        assert noise <= tuning.sigmas[0] <= 2.5 * noise, tuning
        assert tuning.start == before
        assert tuning.chosen.value < tuning.start.value
        assert btr.score(model) == tuning.chosen
        assert tuning.evaluations <= 40 + 1e-9 and tuning.stop in ("converged", "evaluations")


def test_the_result_does_not_depend_on_the_threads_and_follows_the_seed():
    results = []
    for threads in (1, 2, 3):
        with noisy_runs(0.1, 0.4) as model:
            tuning = btr.tune(model, evaluations=12, seed=3, threads=threads)
            results.append((state(model), tuning.chosen, tuning.points))
    assert results[0] == results[1] == results[2]


def test_only_moves_what_it_names_and_the_budget_is_kept():
    with noisy_runs(0.1, 0.4) as model:
        sigmas, theta_i = model.sigmas, model.param("theta_i")
        tuning = btr.tune(model, only=["theta_tau", "alpha"], evaluations=5)
        assert model.sigmas == sigmas and model.param("theta_i") == theta_i
        assert tuning.evaluations <= 5 + 1e-9
        assert tuning.stop == "evaluations" or tuning.stop == "converged"
        one = btr.tune(model, evaluations=1)
        assert one.points == 1 and one.chosen == one.start and one.stop == "evaluations"


@pytest.mark.parametrize("arguments, message", [
    ({"only": "theta_tua"}, "did you mean 'theta_tau'"),
    ({"only": ["alpha", "sigma.ba"]}, "did you mean 'sigma.ab'"),
    ({"only": []}, "would tune nothing"),
    ({"only": ["alpha,theta_i"]}, "one name"),
    ({"evaluations": 0}, "evaluations = 0 is invalid"),
    ({"evaluations": float("nan")}, "evaluations = nan is invalid"),
    ({"seconds": -1}, "seconds = -1 is invalid"),
    ({"seed": -1}, "seed must be a whole number"),
    ({"threads": 1.5}, "threads must be a whole number"),
])
def test_a_refused_tuning_names_why_and_changes_nothing(arguments, message):
    with noisy_runs(0.1, 0.4) as model:
        before = state(model)
        with pytest.raises(btr.Error, match=message):
            btr.tune(model, **arguments)
        assert state(model) == before


def test_a_demo_set_that_cannot_be_scored_is_refused_with_the_reason():
    with noisy_runs(0.1, 0.4, demos=1) as model:
        for call in (lambda: btr.score(model), lambda: btr.tune(model)):
            with pytest.raises(btr.Error, match="at least 2 are needed") as raised:
                call()
            assert raised.value.status == btr.Status.ERROR_NO_DEMONSTRATIONS
    with noisy_runs(0.1, 0.4, samples=8) as model:
        with pytest.raises(btr.Error, match="demonstration 0 has 8 samples"):
            btr.score(model)
    with pytest.raises(btr.Error, match="must be a btr.Model"):
        btr.score("demos.json")
