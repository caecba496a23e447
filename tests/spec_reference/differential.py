"""Differential test: `btr replay` against the reference reading of docs/SPEC.md.

Generates cases with a fixed seed (demo sets in the formats of SPEC §9, inline and
CSV demonstrations, observations with missing readings and readings outside the
channel ranges), runs `btr replay CASE.json` (SPEC §10) on each, and compares every
step's p(I = i), p_end, finished and command with `btr_reference` at the SPEC §12
tolerance. Inputs the SPEC calls errors must make `btr replay` exit non-zero with a
message on stderr, without a panic. The reference itself is checked on the golden
cases first.

A mismatch is shrunk (fewer observations, demonstrations, sensors, samples, parameters)
and the smallest failing case is kept in a directory. Mismatches that are understood
and reported (KNOWN_MISMATCHES, tests/spec_reference/findings/) are counted by name and
do not fail the run, as long as their own minimal cases still show them.

Usage: python3 tests/spec_reference/differential.py [--cases N] [--seed S] [--keep DIR]
The binary is $BTR_BIN, default target/release/btr (built when missing). Golden cases
are in tests/golden of the repository.
"""

import argparse
import copy
import glob
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # btr_reference beside it
import btr_reference as ref  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

# Mismatches between the library and the reference that are understood and reported,
# each with a minimal case in tests/spec_reference/findings/NAME/case.json (findings/
# README.md has the details). A mismatching case that one of them explains is counted
# under its name instead of failing the run. Each finding's own case must still
# mismatch in its way: once the library is fixed the run fails until the entry is
# removed, so the list only holds what is still wrong.


def _zero_likelihood_first(outcome):
    """The reference met a likelihood of exactly 0 at or before the first difference."""
    first = outcome.first_step
    if first >= len(outcome.reference):
        return isinstance(outcome.reference_error, ref.DegenerateError)
    return any(r["zero_likelihood"] for r in outcome.reference[: first + 1])


def _p_trajectory(record, n):
    p = record.get("p_trajectory")
    return p if isinstance(p, list) and len(p) == n else [math.nan] * n


KNOWN_MISMATCHES = [
    {
        "name": "zero-likelihood",
        "spec": "§6 seg(a, b) = (erf((b − z)/(√2σ)) − erf((a − z)/(√2σ))) / (4 (b − a)); "
        "factor_k(t) = ((1 − α)(d_t + ε) + α / R_k) ^ weight_k. §7: If the total is 0, [...] "
        "the step fails with a degenerate error",
        "what": "with α = 0 and ε = 0, a reading so far from a sample that the formula gives "
        "d_t = 0 (both erf round alike, or the density at a underflows) has factor 0; btr "
        "puts a positive tail value in its place, so such samples stay possible and a step "
        "where every sample is that far succeeds instead of failing as degenerate "
        "(deliberate: the exact density is positive; see README.md, Failure modes)",
        "applies": _zero_likelihood_first,
    },
]


# ---------------------------------------------------------------------------
# The binary


def btr_binary():
    """$BTR_BIN, else target/release/btr of this repository, built when missing."""
    if os.environ.get("BTR_BIN"):
        return os.environ["BTR_BIN"]
    path = os.path.join(REPO, "target", "release", "btr")
    if not os.path.exists(path):
        subprocess.run(
            ["nice", "-n", "19", "cargo", "build", "--release", "--locked", "-j2", "--bin", "btr"],
            cwd=REPO,
            check=True,
        )
    return path


def run_btr(binary, case_path):
    """`btr replay CASE.json`: (exit status, parsed stdout records, stderr)."""
    proc = subprocess.run([binary, "replay", case_path], capture_output=True, text=True, timeout=60)
    records = []
    for line in proc.stdout.splitlines():
        if line.strip():
            try:
                records.append(json.loads(line))
            except ValueError:
                records.append({"unparsable": line})
    return proc.returncode, records, proc.stderr


# ---------------------------------------------------------------------------
# Cases: an in-memory demo set + observations, written in the formats of SPEC §9


def write_case(case, directory):
    """Writes case.json (+ one CSV per CSV demonstration) into directory; returns the path.

    case["raw"] maps a quoted placeholder to JSON text put in its place (1e400, NaN),
    which json.dumps cannot write.
    """
    os.makedirs(directory, exist_ok=True)
    demos = []
    for i, demo in enumerate(case["demos"]):
        if demo.get("csv"):
            name = f"demo-{i}.csv"
            write_demo_csv(case, demo, os.path.join(directory, name))
            demos.append({"file": name, **demo.get("keys", {})})
        else:
            entry = {k: v for k, v in demo.items() if k in ("name", "sensors", "motors")}
            demos.append({**entry, **demo.get("keys", {})})
    doc = dict(case.get("extra", {}))
    doc.update({"channels": case["channels"], "demos": demos, "observations": case["observations"]})
    if case.get("params") is not None:
        doc["params"] = case["params"]
    text = json.dumps(doc, indent=1)
    for placeholder, raw in case.get("raw", {}).items():
        text = text.replace(json.dumps(placeholder), raw)
    path = os.path.join(directory, "case.json")
    with open(path, "w") as f:
        f.write(text)
    return path


def write_demo_csv(case, demo, path):
    """A demo CSV (§9): the header given (any order, maybe a time column), one row a sample."""
    sensor_names = [c["name"] for c in case["channels"] if c["kind"] == "sensor"]
    motor_names = [c["name"] for c in case["channels"] if c["kind"] == "motor"]
    header = demo.get("header") or sensor_names + motor_names
    lines = [",".join(header)]
    for t, (s, m) in enumerate(zip(demo["sensors"], demo["motors"])):
        values = dict(zip(sensor_names, s))
        values.update(zip(motor_names, m))
        values["time"] = round(t * 0.1, 1)
        lines.append(",".join(csv_text(values.get(h, "")) for h in header))
    lines.extend(demo.get("extra_lines", []))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def csv_text(value):
    """A CSV field: text as it is (for bad values), numbers in full precision."""
    return value if isinstance(value, str) else repr(float(value))


# ---------------------------------------------------------------------------
# Random valid cases


def walk(rng, start, lo, hi, length, step, hold):
    """A random walk kept within [lo, hi], repeating the last value with probability hold."""
    values, x = [], start
    for _ in range(length):
        if values and rng.random() < hold:
            values.append(values[-1])
            continue
        x = min(max(x + rng.gauss(0, step), lo), hi)
        values.append(round(x, 4))
    return values


def random_params(rng):
    """Each §8 parameter over its valid range, or left to its default."""
    choices = {
        "theta_tau": [0.05, 0.1, 0.3, 0.5, 1.0, 2.0, 4.0, round(rng.uniform(0.02, 3), 4)],
        "theta_i": [0, 0.0, 1e-8, 1e-3, 0.05, 0.3, 1.0, 1],  # JSON integers too
        "alpha": [0, 0.0, 0.0, 0.01, 0.2, 0.5, 1.0],
        "oversampling": [1, 2, 3, 4, 5],
        "window_cut": [0.001, 0.02, 0.1, 0.5, 0.9],
        "end_steps": [1, 2, 3, 5, 10, 50],
        "end_probability": [0.3, 0.5, 0.9, 0.99, 1.0, 1],
        "obs_epsilon": [0.0, 1e-150, 1e-100, 1e-20, 1e-5],
        "normalization": ["range", "none"],
        "observation_model": ["gaussian", "cauchy"],
        "command_mode": ["mean"],
        "threads": [0, 1, 2],
        # §16: levels around the surprises of these cases (a few nats a sensor)
        "lost_threshold": [None, -5.0, -1.0, 0.0, 1.5, 4.0, round(rng.uniform(-8, 12), 3)],
        "lost_window": [1, 2, 3, 5, 8],
        "lost_hysteresis": [0, 0.0, 0.5, 1.0, 3.0],
        "lost_level": [0.001, 0.01, 0.05, 0.5],
        "lost_margin": [0.0, 1.5, 3.0],
    }
    share = {"command_mode": 0.2, "threads": 0.2, "window_cut": 0.3, "lost_level": 0.2, "lost_margin": 0.2}
    params = {}
    for name, values in choices.items():
        if rng.random() < share.get(name, 0.75):
            params[name] = rng.choice(values)
    return params


def random_case(rng):
    """A valid case: channels, parameters, demonstrations and observations (in memory)."""
    n_s, n_m, n_demos = rng.randint(1, 4), rng.randint(1, 3), rng.randint(1, 6)
    sensors, motors = [], []
    for k in range(n_s):
        lo = round(rng.uniform(-5, 5), 3)
        width = rng.choice([0.5, 1.0, 2.0, 5.0, 10.0, round(rng.uniform(0.2, 20), 3)])
        sigma = round(width * rng.choice([0.01, 0.05, 0.1, 0.2, 0.5, rng.uniform(0.005, 1)]), 6)
        channel = {
            "name": f"s{k}",
            "kind": "sensor",
            "min": lo,
            "max": round(lo + width, 3),
            "sigma": max(sigma, 1e-4),
        }
        if rng.random() < 0.3:
            channel["weight"] = rng.choice([0.0, 0.5, 1.0, 2.0, round(rng.uniform(0, 3), 3)])
        sensors.append(channel)
    for k in range(n_m):
        lo = round(rng.uniform(-3, 1), 3)
        channel = {
            "name": f"m{k}",
            "kind": "motor",
            "min": lo,
            "max": round(lo + rng.uniform(0.5, 4), 3),
        }
        if rng.random() < 0.2:
            channel["sigma"] = 0.1  # ignored for motors
        motors.append(channel)
    channels = sensors + motors
    if rng.random() < 0.4:
        rng.shuffle(channels)  # sensor and motor channels interleaved
    sensors = [c for c in channels if c["kind"] == "sensor"]
    motors = [c for c in channels if c["kind"] == "motor"]

    demos = []
    for i in range(n_demos):
        length = rng.choice(
            [2, 2, 3, 4, rng.randint(2, 12), rng.randint(2, 40), rng.randint(20, 40)]
        )
        columns = []
        for c in sensors:
            w = c["max"] - c["min"]
            hold = rng.choice([0.0, 0.0, 0.2, 0.6, 1.0])  # 1.0: a constant sensor
            start = rng.uniform(c["min"] - 0.1 * w, c["max"] + 0.1 * w)
            columns.append(
                walk(rng, start, c["min"] - 0.3 * w, c["max"] + 0.3 * w, length, 0.15 * w, hold)
            )
        motor_columns = []
        for c in motors:
            w = c["max"] - c["min"]
            start = rng.uniform(c["min"], c["max"])
            motor_columns.append(
                walk(rng, start, c["min"] - 0.2 * w, c["max"] + 0.2 * w, length, 0.2 * w, 0.1)
            )
        demo = {
            "sensors": [list(r) for r in zip(*columns)],
            "motors": [list(r) for r in zip(*motor_columns)],
        }
        if rng.random() < 0.3:
            demo["csv"] = True
            header = [c["name"] for c in channels] + (["time"] if rng.random() < 0.5 else [])
            rng.shuffle(header)
            demo["header"] = header
        else:
            if rng.random() < 0.5:
                demo["name"] = f"run-{i}"
        demos.append(demo)

    longest = max(len(d["sensors"]) for d in demos)
    n_obs = rng.choice([1, 2, rng.randint(1, longest + 2), rng.randint(longest, 2 * longest + 5)])
    n_obs = 0 if rng.random() < 0.01 else min(n_obs, 70)
    observations = []
    followed, position, speed = rng.randrange(n_demos), 0.0, rng.uniform(0.5, 1.5)
    noise = rng.choice([0.0, 0.3, 1.0, 3.0])
    missing = rng.choice([0.0, 0.0, 0.1, 0.3])
    for _ in range(n_obs):
        if rng.random() < 0.05:
            followed = rng.randrange(n_demos)
        rows = demos[followed]["sensors"]
        row = rows[min(int(position), len(rows) - 1)]
        position += speed
        obs = []
        for k, c in enumerate(sensors):
            w = c["max"] - c["min"]
            if rng.random() < missing:
                obs.append(None)
            elif rng.random() < 0.05:  # an outlier, maybe outside the range
                obs.append(round(rng.uniform(c["min"] - w, c["max"] + w), 6))
            else:
                obs.append(round(row[k] + rng.gauss(0, noise * c["sigma"]), 6))
        if rng.random() < 0.05:
            obs = [None] * n_s
        observations.append(obs)

    if rng.random() < 0.05:  # whole numbers written as JSON integers
        for demo in demos:
            demo["sensors"] = [[round(v) for v in row] for row in demo["sensors"]]
        observations = [[v if v is None else round(v) for v in o] for o in observations]
    case = {
        "channels": channels,
        "params": random_params(rng),
        "demos": demos,
        "observations": observations,
    }
    if rng.random() < 0.1:
        case["extra"] = {"name": "generated", "expected": []}
    return case


def case_tags(case):
    """What a case exercises, for the summaries and the coverage test."""
    p = dict(ref.DEFAULT_PARAMS)
    p.update(case.get("params") or {})
    sensors = [c for c in case["channels"] if c["kind"] == "sensor"]
    n_motors = len(case["channels"]) - len(sensors)
    lengths = [len(d["sensors"]) for d in case["demos"]]
    tags = {
        p["observation_model"],
        p["normalization"],
        f"N={len(case['demos'])}",
        f"C_r={p['oversampling']}",
        f"n_s={len(sensors)}",
        f"n_m={n_motors}",
    }
    if p["alpha"] == 0:
        tags.add("alpha=0")
    if p["theta_i"] == 0:
        tags.add("theta_i=0")
    if any(all(v is None for v in o) for o in case["observations"]):
        tags.add("all-missing")
    if any(v is None for o in case["observations"] for v in o):
        tags.add("missing")
    if any("weight" in c for c in case["channels"]):
        tags.add("weights")
    if p["lost_threshold"] is not None:
        tags.add("lost_threshold")
    if any(d.get("csv") for d in case["demos"]):
        tags.add("csv")
    if 2 in lengths:
        tags.add("length-2")
    if len(case["observations"]) > max(lengths, default=0):
        tags.add("past-the-end")
    rows = [row for d in case["demos"] for row in d["sensors"]] + case["observations"]
    if any(
        v is not None and not c["min"] <= v <= c["max"]
        for row in rows
        for v, c in zip(row, sensors)
    ):
        tags.add("clamped")
    if any(
        a == b
        for d in case["demos"]
        for r0, r1 in zip(d["sensors"], d["sensors"][1:])
        for a, b in zip(r0, r1)
    ):
        tags.add("repeated-values")
    return tags


# ---------------------------------------------------------------------------
# Comparison


class Outcome:
    """What comparing one case gave: steps compared, differences (step, text), and the
    step where the comparison stopped at a demonstration revived from a subnormal mass."""

    def __init__(self):
        self.steps = 0
        self.diffs = []
        self.underflow_step = None
        self.reference = []  # the reference's records
        self.reference_error = None
        self.tool = []  # btr's records

    def add(self, step, text):
        self.diffs.append((step, text))

    @property
    def first_step(self):
        return min(step for step, _ in self.diffs) if self.diffs else None

    def lines(self):
        return [text for _, text in sorted(self.diffs, key=lambda d: d[0])]


CASES = 500  # random valid cases in a run
SEED = 20261213
TINY = sys.float_info.min  # below it doubles are subnormal and lose precision


def compare(case_path, binary):
    """Runs both on a written case and compares them step by step.

    Subnormal masses: below 2.2e-308 a double keeps only a few bits, so a demonstration
    whose p(I = i) falls there has a time distribution of a few bits, or none at all
    once it rounds to 0. With θ_I > 0 the jumps of §5 scale such a demonstration back up
    to a share θ_I/(N − 1) at the next step (one at exactly 0 has no time distribution
    to scale and stays 0), and the two computations, both correct in doubles, no longer
    agree on its shape. The comparison stops before the first step where a demonstration
    that was subnormal on either side before holds a normal mass on either side.
    """
    out = Outcome()
    try:
        out.reference, out.reference_error = ref.replay_case(case_path)
    except ref.SpecError as e:
        out.add(0, f"the reference rejects a case meant to be valid: {e}")
        return out
    want, want_error = out.reference, out.reference_error
    status, got, stderr = run_btr(binary, case_path)
    out.tool = got
    if want_error is None:
        if status != 0:
            out.add(0, f"btr exited {status}: {stderr.strip()}")
            return out
        if len(got) != len(want):
            out.add(
                min(len(got), len(want)),
                f"btr printed {len(got)} records, the reference has {len(want)} steps",
            )
    elif status == 0 or not stderr.strip() or "panicked" in stderr or len(got) > len(want):
        out.add(
            len(want),
            f"step {len(want)} is degenerate ({want_error}); btr exited {status} after "
            f"{len(got)} records, stderr {stderr.strip()!r}",
        )
    params = ref.load_demo_set(case_path)[0].params
    end_probability = params["end_probability"]
    levels = [] if params["lost_threshold"] is None else [
        params["lost_threshold"], params["lost_threshold"] - params["lost_hysteresis"]]
    on_edge = False  # once the statistic is within §12 tolerance of a level, "lost" may part
    subnormal = set()  # demonstrations that were subnormal on either side
    for t, (g, w) in enumerate(zip(got, want)):
        p_got, p_want = g.get("p_trajectory"), w["p_trajectory"]
        if isinstance(p_got, list) and len(p_got) == len(p_want):
            if any(max(p_got[i], p_want[i]) >= TINY for i in subnormal):
                out.underflow_step = t
                out.diffs = [d for d in out.diffs if d[0] < t]
                break
            subnormal.update(
                i for i, (a, b) in enumerate(zip(p_got, p_want)) if 0 < a < TINY or 0 < b < TINY
            )
        out.steps += 1
        for text in compare_record(t, g, w, end_probability):
            out.add(t, text)
        on_edge |= any(ref.close(w["lost_statistic"], level) for level in levels)
        if not on_edge and g.get("lost") != w["lost"]:
            out.add(t, f"step {t}: lost btr {g.get('lost')!r}, reference {w['lost']!r}")
    return out


def compare_record(t, got, want, end_probability):
    diffs = []
    if got.get("step") != t:
        diffs.append(f"step {t}: record numbered {got.get('step')!r}")
    for key in ("p_trajectory", "command"):
        g, w = got.get(key), want[key]
        if not isinstance(g, list) or len(g) != len(w):
            diffs.append(f"step {t}: {key} {g!r}, want {len(w)} values")
            continue
        for k, (a, b) in enumerate(zip(g, w)):
            if not (isinstance(a, (int, float)) and ref.close(a, b)):
                diffs.append(f"step {t}: {key}[{k}] btr {a!r}, reference {b!r}")
    for key in ("p_end", "surprise"):
        g = got.get(key)
        if not (isinstance(g, (int, float)) and ref.close(g, want[key])):
            diffs.append(f"step {t}: {key} btr {g!r}, reference {want[key]!r}")
    # finished is p_end > end_probability: exact, unless p_end is within the §12
    # tolerance of the threshold, where rounding may decide either way.
    if got.get("finished") != want["finished"] and not ref.close(want["p_end"], end_probability):
        diffs.append(
            f"step {t}: finished btr {got.get('finished')!r}, reference {want['finished']!r}"
        )
    return diffs


# ---------------------------------------------------------------------------
# Shrinking a failing case


def smaller_cases(case, first_step):
    """Candidate cases one simplification away from case."""
    if len(case["observations"]) > first_step + 1:
        c = copy.deepcopy(case)
        c["observations"] = c["observations"][: first_step + 1]
        yield c
    if len(case["observations"]) > 1:
        c = copy.deepcopy(case)
        del c["observations"][0]
        yield c
    for i in range(len(case["demos"])):
        if len(case["demos"]) > 1:
            c = copy.deepcopy(case)
            del c["demos"][i]
            yield c
    for kind, key in (("sensor", "sensors"), ("motor", "motors")):
        indices = [j for j, ch in enumerate(case["channels"]) if ch["kind"] == kind]
        if len(indices) < 2:
            continue
        for k, j in enumerate(indices):
            c = copy.deepcopy(case)
            name = c["channels"][j]["name"]
            del c["channels"][j]
            for d in c["demos"]:
                for row in d[key]:
                    del row[k]
                if d.get("header"):
                    d["header"] = [h for h in d["header"] if h != name]
            if kind == "sensor":
                for o in c["observations"]:
                    del o[k]
            yield c
    for i, d in enumerate(case["demos"]):
        if len(d["sensors"]) > 2:
            for cut in (slice(1, None), slice(None, -1)):
                c = copy.deepcopy(case)
                c["demos"][i]["sensors"] = d["sensors"][cut]
                c["demos"][i]["motors"] = d["motors"][cut]
                yield c
        if d.get("csv"):
            c = copy.deepcopy(case)
            c["demos"][i] = {"sensors": d["sensors"], "motors": d["motors"]}
            yield c
    for name in list(case.get("params") or {}):
        c = copy.deepcopy(case)
        del c["params"][name]
        yield c


def classify(outcome):
    """None when the case agrees, else the name of the known mismatch, else "unexplained"."""
    if not outcome.diffs:
        return None
    for entry in KNOWN_MISMATCHES:
        if entry["applies"](outcome):
            return entry["name"]
    return "unexplained"


def shrink(case, binary, workdir, budget=400):
    """Greedy: keep any one-step simplification that mismatches in the same way."""
    outcome = compare(write_case(case, workdir), binary)
    kind = classify(outcome)
    improved = True
    while improved and budget > 0:
        improved = False
        for candidate in smaller_cases(case, outcome.first_step):
            budget -= 1
            shutil.rmtree(workdir, ignore_errors=True)
            cand = compare(write_case(candidate, workdir), binary)
            if classify(cand) == kind:
                case, outcome, improved = candidate, cand, True
                break
            if budget <= 0:
                break
    shutil.rmtree(workdir, ignore_errors=True)
    write_case(case, workdir)
    return case, outcome


# ---------------------------------------------------------------------------
# Inputs the SPEC calls errors


def base_case(rng):
    """A small valid case: two sensors, one motor, one inline and one CSV demonstration."""
    channels = [
        {"name": "left", "kind": "sensor", "min": 0.0, "max": 2.0, "sigma": 0.2},
        {"name": "right", "kind": "sensor", "min": -1.0, "max": 1.0, "sigma": 0.1},
        {"name": "speed", "kind": "motor", "min": -1.0, "max": 1.0},
    ]
    demos = []
    for csv_demo in (False, True):
        length = rng.randint(3, 8)
        demo = {
            "sensors": [
                [round(rng.uniform(0, 2), 3), round(rng.uniform(-1, 1), 3)] for _ in range(length)
            ],
            "motors": [[round(rng.uniform(-1, 1), 3)] for _ in range(length)],
        }
        if csv_demo:
            demo["csv"] = True
            demo["header"] = ["time", "right", "speed", "left"]
        demos.append(demo)
    observations = [[round(rng.uniform(0, 2), 3), round(rng.uniform(-1, 1), 3)] for _ in range(4)]
    return {"channels": channels, "params": {}, "demos": demos, "observations": observations}


def put_raw(case, container, key, text):
    """Puts JSON text that json.dumps cannot write (1e400, NaN) at container[key]."""
    placeholder = f"@raw-{len(case.setdefault('raw', {}))}@"
    container[key] = placeholder
    case["raw"][placeholder] = text


INLINE, FROM_CSV = 0, 1  # the demonstrations of base_case


def error_cases(rng):
    """(name, case, words the message must contain, known mismatch or None) for every
    error the SPEC names. "{file}" in the words stands for the case file (§9: every
    loader error names the file)."""
    cases = []

    def error(name, words=(), known=None):
        def register(mutate):
            case = base_case(rng)
            mutate(case)
            cases.append((name, case, words, known))

        return register

    def truncate(demo, samples):
        demo["sensors"], demo["motors"] = demo["sensors"][:samples], demo["motors"][:samples]

    # §9 loader errors.
    error("inline demo with one sample", ["{file}"])(lambda c: truncate(c["demos"][INLINE], 1))
    error("CSV demo with one sample", ["demo-1.csv"])(lambda c: truncate(c["demos"][FROM_CSV], 1))
    error("CSV demo with no samples", ["demo-1.csv"])(lambda c: truncate(c["demos"][FROM_CSV], 0))
    error("inline sensor row too short", ["{file}"])(
        lambda c: c["demos"][INLINE]["sensors"][1].pop()
    )
    error("inline motor row too long", ["{file}"])(
        lambda c: c["demos"][INLINE]["motors"][0].append(0.5)
    )
    error("CSV row too short", ["demo-1.csv"])(
        lambda c: c["demos"][FROM_CSV].update(extra_lines=["0.9,0.1,0.2"])
    )
    error("CSV row too long", ["demo-1.csv"])(
        lambda c: c["demos"][FROM_CSV].update(extra_lines=["0.9,0.1,0.2,0.3,0.4"])
    )
    for text in ("1e400", "-1e400", "NaN", "Infinity"):
        error(f"inline sensor value {text}", ["{file}"])(
            lambda c, text=text: put_raw(c, c["demos"][INLINE]["sensors"][1], 0, text)
        )
    error("inline motor value 1e400", ["{file}"])(
        lambda c: put_raw(c, c["demos"][INLINE]["motors"][2], 0, "1e400")
    )
    for text in ("nan", "inf", "-inf", "1e400", "NaN", "fast"):
        error(f"CSV value {text}", ["demo-1.csv"])(
            lambda c, text=text: c["demos"][FROM_CSV]["sensors"][1].__setitem__(0, text)
        )
    error("CSV without the column of a channel", ["demo-1.csv", "left"])(
        lambda c: c["demos"][FROM_CSV].update(header=["time", "right", "speed"])
    )
    error("CSV file missing", ["demo-1.csv"])(lambda c: c.update(remove=["demo-1.csv"]))
    # §9 unknown keys: refused, naming the key and the closest known one.
    error("unknown parameter", ["{file}", "params", "theta_I", "theta_i"])(
        lambda c: c["params"].update(theta_I=0.001)
    )
    error("unknown channel key", ["{file}", "channels[1]", "sigam", "sigma"])(
        lambda c: c["channels"][1].update(sigam=0.1)
    )
    error("unknown inline demo key", ["{file}", "demos[0]", "motor", "motors"])(
        lambda c: c["demos"][INLINE].update(keys={"motor": [[0.0]]})
    )
    error("unknown CSV demo key", ["{file}", "demos[1]", "fiel", "file"])(
        lambda c: c["demos"][FROM_CSV].update(keys={"fiel": "other.csv"})
    )
    error("unknown top-level key", ["{file}", "param", "params"])(
        lambda c: c.update(extra={"param": {}})
    )
    error("CSV with two columns of one channel", ["demo-1.csv", "right"])(
        lambda c: c["demos"][FROM_CSV].update(header=["left", "right", "speed", "right"])
    )
    error("unknown channel kind", ["{file}", "actuator"])(
        lambda c: c["channels"][2].update(kind="actuator")
    )
    error("duplicate channel names", ["{file}", "left"])(
        lambda c: c["channels"][1].update(name="left")
    )

    @error("no sensor channel", ["{file}"])
    def _(c):
        del c["channels"][0:2]
        for d in c["demos"]:
            d["sensors"] = [[] for _ in d["sensors"]]
        c["observations"] = [[] for _ in c["observations"]]

    @error("no motor channel", ["{file}"])
    def _(c):
        del c["channels"][2]
        for d in c["demos"]:
            d["motors"] = [[] for _ in d["motors"]]

    # §2 channels.
    error("sensor without sigma", ["{file}", "sigma"])(lambda c: c["channels"][0].pop("sigma"))
    error("sensor sigma 0", ["{file}", "sigma"])(lambda c: c["channels"][0].update(sigma=0.0))
    error("sensor sigma < 0", ["{file}", "sigma"])(lambda c: c["channels"][1].update(sigma=-0.1))
    error("negative weight", ["{file}", "weight"])(lambda c: c["channels"][1].update(weight=-1.0))
    error("min equal to max", ["{file}"])(lambda c: c["channels"][0].update(min=2.0))
    error("min above max", ["{file}"])(lambda c: c["channels"][2].update(min=1.5))
    # §8 parameters: the message names the parameter and the value.
    invalid = {
        "theta_tau": [0, -0.3],
        "theta_i": [-0.1, 1.5],
        "alpha": [-0.01, 1.01],
        "oversampling": [0, -2, 1.5],
        "window_cut": [0, 1, 1.5],
        "end_steps": [0, 2.5],
        "end_probability": [0, -0.5, 1.5],
        "obs_epsilon": [-1e-10],
        "normalization": ["minmax"],
        "observation_model": ["laplace"],
        "command_mode": ["median"],
        "threads": [-1, 0.5],
    }
    for name, values in invalid.items():
        for value in values:
            error(f"{name} = {value!r}", [name, str(value)])(
                lambda c, name=name, value=value: c["params"].update({name: value})
            )
    error("theta_tau = 1e400", ["theta_tau"])(
        lambda c: put_raw(c, c["params"], "theta_tau", "1e400")
    )
    # §9: a replay from a model without demonstrations.
    error("no demonstrations")(lambda c: c.update(demos=[]))
    # §6: ±∞ readings; §11: a reading vector of the wrong width.
    for text in ("1e400", "-1e400"):
        error(f"observation {text}")(lambda c, text=text: put_raw(c, c["observations"][2], 1, text))
    error("observation too short")(lambda c: c["observations"][1].pop())
    error("observation too long")(lambda c: c["observations"][0].append(0.5))

    # §7: a step whose total is 0 (α = 0, ε = 0, a reading far from every sample).
    @error("degenerate step", known="zero-likelihood")
    def _(c):
        c["params"].update(alpha=0.0, obs_epsilon=0.0)
        c["channels"][0]["sigma"] = 0.001
        for d in c["demos"]:
            for row in d["sensors"]:
                row[0] = 0.0
        c["observations"][2] = [2.0, None]

    return cases


def check_error_case(name, case, words, binary, directory):
    """The error case must be rejected by the reference and make btr fail cleanly."""
    path = write_case(case, directory)
    for name in case.get("remove", []):
        os.remove(os.path.join(directory, name))
    problems = []
    try:
        records, error = ref.replay_case(path)
        if error is None:
            problems.append(f"the reference accepts it ({len(records)} steps)")
    except ref.SpecError:
        pass
    status, _, stderr = run_btr(binary, path)
    if status == 0:
        problems.append("btr exited 0")
    elif status < 0 or status == 101 or "panicked" in stderr:
        problems.append(f"btr crashed (status {status}): {stderr.strip()!r}")
    elif not stderr.strip():
        problems.append(f"btr exited {status} with nothing on stderr")
    else:
        for word in words:
            word = word.replace("{file}", os.path.basename(path))
            if word not in stderr:
                problems.append(f"the message does not name {word!r}: {stderr.strip()!r}")
    return problems, stderr.strip()


# ---------------------------------------------------------------------------
# Golden cases through the reference


def golden_dir():
    return os.path.join(REPO, "tests", "golden")


def check_golden():
    """Runs the reference on every golden case; returns (cases, steps, failures)."""
    paths = sorted(glob.glob(os.path.join(golden_dir(), "*.json")))
    failures, steps = [], 0
    for path in paths:
        with open(path) as f:
            expected = json.load(f)["expected"]
        records, error = ref.replay_case(path)
        if error is not None or len(records) != len(expected):
            failures.append(f"{os.path.basename(path)}: {error or len(records)} steps")
            continue
        for t, (got, want) in enumerate(zip(records, expected)):
            steps += 1
            pairs = [
                ("p_end", got["p_end"], want["p_end"]),
                ("p_last_cell", got["p_last_cell"], want["p_last_cell"]),
            ]
            pairs += [
                (f"p_trajectory[{k}]", a, b)
                for k, (a, b) in enumerate(zip(got["p_trajectory"], want["p_trajectory"]))
            ]
            pairs += [
                (f"command[{k}]", a, b)
                for k, (a, b) in enumerate(zip(got["command"], want["command"]))
            ]
            bad = [f"{n} {a!r} want {b!r}" for n, a, b in pairs if not ref.close(a, b)]
            if got["finished"] != want["finished"]:
                bad.append(f"finished {got['finished']} want {want['finished']}")
            if bad:
                failures.append(f"{os.path.basename(path)} step {t}: " + "; ".join(bad))
    return len(paths), steps, failures


# ---------------------------------------------------------------------------


def run_random_cases(binary, cases, seed, keep):
    """The random valid cases; returns True when all agree or are explained."""
    rng = random.Random(seed)
    scratch = tempfile.mkdtemp(prefix="btr-differential-")
    steps, degenerate, underflow = 0, 0, 0
    explained, unexplained = {}, []
    try:
        for index in range(cases):
            case = random_case(rng)
            directory = os.path.join(scratch, f"case-{index}")
            outcome = compare(write_case(case, directory), binary)
            shutil.rmtree(directory, ignore_errors=True)
            steps += outcome.steps
            degenerate += outcome.reference_error is not None
            underflow += outcome.underflow_step is not None
            kind = classify(outcome)
            if kind == "unexplained":
                unexplained.append((index, case))
            elif kind:
                explained.setdefault(kind, []).append((index, case))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print(
        f"random cases: {cases}, {steps} steps compared ({degenerate} where the reference ends in a degenerate "
        f"step, {underflow} stopped at a demonstration revived from a subnormal mass)"
    )
    ok = True
    for entry in KNOWN_MISMATCHES:
        hits = [index for index, _ in explained.get(entry["name"], [])]
        print(f"  explained by known mismatch {entry['name']!r}: {len(hits)} cases {hits}")
    print(f"  unexplained mismatches: {len(unexplained)}")
    if unexplained:
        ok = False
        print(f"  cases: {[index for index, _ in unexplained]}")
        index, case = min(unexplained, key=lambda u: case_size(u[1]))
        kept = os.path.join(keep, f"case-{index}")
        case, outcome = shrink(case, binary, kept)
        print(
            f"  smallest, case {index}, shrunk and kept in {kept} ({', '.join(sorted(case_tags(case)))}):"
        )
        for line in outcome.lines()[:20]:
            print(f"    {line}")
    return ok


def run_error_cases(binary, seed, keep):
    """The inputs the SPEC calls errors; returns True when btr rejects all of them cleanly
    (or fails on one as a known mismatch says it does)."""
    scratch = tempfile.mkdtemp(prefix="btr-differential-errors-")
    cases = error_cases(random.Random(seed))
    failures = 0
    try:
        for n, (name, case, words, known) in enumerate(cases):
            directory = os.path.join(scratch, f"error-{n}")
            problems, _ = check_error_case(name, case, words, binary, directory)
            if problems and known:
                print(f"  error case {name!r}: known mismatch {known!r}: " + "; ".join(problems))
            elif known:
                failures += 1
                print(f"  error case {name!r} is now rejected: drop known={known!r}")
            elif problems:
                failures += 1
                kept = os.path.join(keep, f"error-{n}")
                shutil.copytree(directory, kept, dirs_exist_ok=True)
                print(f"  error case {name!r} (kept in {kept}): " + "; ".join(problems))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"error cases: {len(cases)}, {len(cases) - failures} as expected")
    return failures == 0


# Minimal cases of mismatches that were fixed in the library: they must now agree.
REGRESSIONS = sorted(glob.glob(os.path.join(HERE, "regressions", "*.json")))


def run_findings(binary):
    """Each known mismatch on its own minimal case (True when all still mismatch), and
    each fixed one (True when it agrees)."""
    ok = True
    for path in REGRESSIONS:
        outcome = compare(path, binary)
        if outcome.diffs:
            ok = False
            print(f"  fixed finding {os.path.relpath(path, REPO)} mismatches again:")
            for line in outcome.lines()[:5]:
                print(f"    {line}")
        else:
            print(f"  fixed finding {os.path.relpath(path, REPO)}: agrees")
    for entry in KNOWN_MISMATCHES:
        path = os.path.join(HERE, "findings", entry["name"], "case.json")
        outcome = compare(path, binary)
        kind = classify(outcome)
        if kind == entry["name"]:
            print(
                f"  known mismatch {entry['name']!r} ({os.path.relpath(path, REPO)}): {entry['what']}"
            )
            print(f"    SPEC {entry['spec']}")
            print(f"    first difference: {outcome.lines()[0]}")
        else:
            ok = False
            print(
                f"  known mismatch {entry['name']!r}: its case now gives {kind or 'agreement'}; "
                "if the library was fixed, remove the entry from KNOWN_MISMATCHES"
            )
    return ok


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cases", type=int, default=CASES, help=f"random valid cases (default {CASES})"
    )
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument(
        "--keep",
        default=os.path.join(REPO, "build", "spec_reference"),
        help="where failing cases are kept (default build/spec_reference)",
    )
    args = parser.parse_args(argv)

    n_golden, golden_steps, golden_failures = check_golden()
    reproduced = n_golden - len({f.split()[0] for f in golden_failures})
    print(f"reference on golden cases: {reproduced}/{n_golden} reproduced, {golden_steps} steps")
    for f in golden_failures:
        print(f"  golden mismatch: {f}")
    ok = n_golden > 0 and not golden_failures

    binary = btr_binary()
    shutil.rmtree(args.keep, ignore_errors=True)
    ok &= run_findings(binary)
    ok &= run_random_cases(binary, args.cases, args.seed, args.keep)
    ok &= run_error_cases(binary, args.seed + 1, args.keep)
    print("ok" if ok else "FAILED")
    return 0 if ok else 1


def case_size(case):
    cells = sum(len(d["sensors"]) for d in case["demos"]) * len(case["channels"])
    return cells * len(case["observations"])


if __name__ == "__main__":
    sys.exit(main())
