"""SPEC §12 conformance: every golden case through the Python binding."""

import pytest

import btr
from conftest import assert_close, golden_cases, golden_dir, load_case, observations_of

CASES = golden_cases()


def test_golden_cases_are_there():
    assert CASES, f"no golden cases in {golden_dir()}"


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_golden_case(path):
    case = load_case(path)
    observations = observations_of(case)
    assert observations and len(observations) == len(case["expected"])
    with btr.Model.from_file(path) as model, btr.Replay(model) as replay:
        for t, (obs, want) in enumerate(zip(observations, case["expected"])):
            what = f"{path.name} step {t}"
            command = replay.step(obs)
            assert_close(replay.trajectory_probabilities(), want["p_trajectory"], f"{what} p_trajectory")
            assert_close(command, want["command"], f"{what} command")
            assert_close(replay.end_probability, want["p_end"], f"{what} p_end")
            assert replay.finished == want["finished"], f"{what} finished"
            assert replay.step_count == t + 1
