"""docs/SPEC.md read a second time: the reference on the golden cases, and `btr replay`
compared with it on generated cases (differential.py; the binary is $BTR_BIN, default
target/release/btr)."""

import random

import differential


def test_reference_reproduces_every_golden_case():
    cases, steps, failures = differential.check_golden()
    assert cases > 0, f"no golden cases in {differential.golden_dir()} "
    assert not failures, "\n".join(failures)
    assert steps > 0


def test_known_mismatches_still_show_on_their_cases():
    assert differential.run_findings(differential.btr_binary())


def test_btr_replay_matches_the_reference_on_generated_cases(tmp_path):
    binary = differential.btr_binary()
    assert differential.run_random_cases(
        binary, differential.CASES, differential.SEED, str(tmp_path)
    )


def test_btr_replay_rejects_what_the_spec_calls_errors(tmp_path):
    assert differential.run_error_cases(
        differential.btr_binary(), differential.SEED + 1, str(tmp_path)
    )


def test_generated_cases_cover_the_spec():
    """The generator reaches what the comparison is meant to exercise."""
    rng = random.Random(differential.SEED)
    tags = set()
    for _ in range(differential.CASES):
        tags |= differential.case_tags(differential.random_case(rng))
    wanted = {
        "gaussian",
        "cauchy",
        "range",
        "none",
        "alpha=0",
        "theta_i=0",
        "missing",
        "all-missing",
        "weights",
        "lost_threshold",
        "csv",
        "N=1",
        "N=6",
        "length-2",
        "repeated-values",
        "clamped",
        "past-the-end",
        "C_r=1",
        "C_r=5",
        "n_s=4",
        "n_m=3",
    }
    assert wanted <= tags, f"never generated: {sorted(wanted - tags)}"
