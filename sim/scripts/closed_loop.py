#!/usr/bin/env python3
"""Pieces of scripts/sim-closed-loop.sh and its test that are easier in Python.

  closed_loop.py demo-set CHANNELS.json OUT.json CSV...   demo set listing the CSVs (paths relative to OUT)
  closed_loop.py time-limit CSV...                        2 x the longest demonstration (rows), as btr-sim eval
  closed_loop.py check-lengths RECORD.json CSV...         each CSV has the samples the simulator recorded
  closed_loop.py same-demos REFERENCE.json DEMOSET.json   the same demonstrations, sample by sample, exactly
  closed_loop.py same-trials EVAL.json CLOSED.json        the same outcome for every trial, and the same counts
  closed_loop.py report SUMMARY.json MIDDLEWARE [NAME=STATS.json]...   the summary with the measured figures
"""
import csv
import json
import math
import os
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def csv_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def demo_set(channels, out, *files):
    skeleton = load(channels)
    base = os.path.dirname(os.path.abspath(out))
    skeleton["demos"] = [{"file": os.path.relpath(os.path.abspath(f), base)} for f in files]
    with open(out, "w") as f:
        json.dump(skeleton, f, indent=1)
        f.write("\n")
    return 0


def time_limit(*files):
    longest = max(len(csv_rows(f)[1]) for f in files)
    print(math.ceil(longest * 2.0))
    return 0


def check_lengths(record, *files):
    demos = load(record)["demos"]
    if len(demos) != len(files):
        print("%d demonstrations recorded, %d CSV files" % (len(demos), len(files)), file=sys.stderr)
        return 1
    bad = 0
    for d, f in zip(demos, files):
        n = len(csv_rows(f)[1])
        if n != d["samples"]:
            print("%s: %d samples, the demonstration had %d" % (f, n, d["samples"]), file=sys.stderr)
            bad += 1
    return 1 if bad else 0


def demos_of(path):
    """(channel names, [(sensor rows, motor rows)]) of a demo-set file, inline or CSV demos."""
    d = load(path)
    names = [c["name"] for c in d["channels"]]
    kinds = [c["kind"] for c in d["channels"]]
    sensors = [n for n, k in zip(names, kinds) if k == "sensor"]
    motors = [n for n, k in zip(names, kinds) if k == "motor"]
    out = []
    for demo in d["demos"]:
        if "file" in demo:
            header, rows = csv_rows(os.path.join(os.path.dirname(path), demo["file"]))
            col = {n: i for i, n in enumerate(header)}
            s = [[float(r[col[n]]) for n in sensors] for r in rows]
            m = [[float(r[col[n]]) for n in motors] for r in rows]
        else:
            s, m = demo["sensors"], demo["motors"]
        out.append((s, m))
    return names, out


def same_demos(reference, candidate):
    names_a, a = demos_of(reference)
    names_b, b = demos_of(candidate)
    problems = []
    if names_a != names_b:
        problems.append("channels differ: %s vs %s" % (names_a, names_b))
    if len(a) != len(b):
        problems.append("%d demonstrations vs %d" % (len(a), len(b)))
    samples = 0
    for i, (x, y) in enumerate(zip(a, b)):
        if len(x[0]) != len(y[0]):
            problems.append("demonstration %d: %d samples vs %d" % (i, len(x[0]), len(y[0])))
            continue
        for k, (sx, sy, mx, my) in enumerate(zip(x[0], y[0], x[1], y[1])):
            samples += 1
            if sx != sy or mx != my:  # exact: full precision on both sides
                problems.append("demonstration %d sample %d: %s %s vs %s %s" % (i, k, sx, mx, sy, my))
                break
    for p in problems[:10]:
        print(p, file=sys.stderr)
    if not problems:
        print("%d demonstrations, %d samples, all equal" % (len(a), samples))
    return 1 if problems else 0


def same_trials(evaluation, closed):
    e, c = load(evaluation), load(closed)
    problems = []
    for key in ("task", "trials", "seed", "record_seed", "counts", "outcomes", "by_condition"):
        if e.get(key) != c.get(key):
            problems.append("%s: in-process %s, closed loop %s" % (key, e.get(key), c.get(key)))
    te, tc = e.get("trial_outcomes", []), c.get("trial_outcomes", [])
    if len(te) != len(tc):
        problems.append("%d trial outcomes in-process, %d in closed loop" % (len(te), len(tc)))
    for k, (x, y) in enumerate(zip(te, tc)):
        if x != y:
            problems.append("trial %d: in-process %s, closed loop %s" % (k, x, y))
    for p in problems[:20]:
        print(p, file=sys.stderr)
    if not problems:
        print("%d trials, the same outcome for each: %s" % (len(te), e["counts"]))
    return 1 if problems else 0


def report(summary, middleware, *stats):
    s = load(summary)
    s["middleware"] = middleware
    for item in stats:
        name, path = item.split("=", 1)
        if os.path.exists(path):
            s[name] = load(path)
    print(json.dumps(s))
    return 0


COMMANDS = {"demo-set": demo_set, "time-limit": time_limit, "check-lengths": check_lengths,
            "same-demos": same_demos, "same-trials": same_trials, "report": report}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.stderr.write(__doc__)
        sys.exit(2)
    sys.exit(COMMANDS[sys.argv[1]](*sys.argv[2:]))
