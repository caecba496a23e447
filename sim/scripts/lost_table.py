#!/usr/bin/env python3
"""The lost study's tables (sim/results/lost.md) from the lost.json of one or more
evaluation seeds (btr-sim lost), every seed's runs pooled.

Usage: sim/scripts/lost_table.py DIR/lost.json [DIR/lost.json ...]

Per task: the clean trials, the calibrated threshold and its rule, the clean runs the
stop halted (all, and those that succeed without it), clean success without and with
the stop. Per task and fault: the AUROC of the per-run score (the largest S_t over
the steps after the fault, against the clean twin's over the same steps; ties count
half), the faulty runs found lost after the fault and before it, the steps from the
fault to `lost` (the fault's own step counts 1), and the runs that touch a wall after
the fault without and with the stop.
"""

import json
import statistics
import sys
from collections import defaultdict

FAULTS = ["kidnapped", "new_wall", "proximeter_stuck", "camera_stuck"]


def auroc(faulty, clean):
    if not faulty or not clean:
        return None
    wins = 0.0
    for f in faulty:
        for c in clean:
            wins += 1.0 if f > c else 0.5 if f == c else 0.0
    return wins / (len(faulty) * len(clean))


def quantile(values, q):
    """The value at rank round((n - 1) q) of the sorted values (as the study's)."""
    if not values:
        return None
    v = sorted(values)
    return v[round((len(v) - 1) * q)]


def pct(x):
    return "-" if x is None else f"{100 * x:.1f} %"


def num(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def main(paths):
    tables = [json.load(open(p)) for p in paths]
    seeds = [t["config"]["seed"] for t in tables]
    tasks = []
    clean_rows = defaultdict(list)
    clean_runs = defaultdict(list)
    runs = defaultdict(list)
    for t in tables:
        for row in t["clean"]:
            if row["task"] not in tasks:
                tasks.append(row["task"])
            clean_rows[row["task"]].append(row)
        for r in t["clean_runs"]:
            clean_runs[r["task"]].append(r)
        for r in t["runs"]:
            runs[(r["task"], r["fault"])].append(r)
    print(f"Evaluation seeds {', '.join(map(str, seeds))}; demonstrations of record seed "
          f"{tables[0]['config']['record_seed']}; window {tables[0]['config']['window']}, "
          f"hysteresis {tables[0]['config']['hysteresis']}, level {tables[0]['config']['level']}.")
    print()
    print("| task | clean trials | threshold h (rule, folds kept / singular) | fold max S_t median / max "
          "| clean max S_t median / q90 / q99 | clean runs stopped | clean successes stopped "
          "| clean success without / with the stop |")
    print("|---|---|---|---|---|---|---|---|")
    for task in tasks:
        rows = clean_rows[task]
        thresholds = {round(r["threshold"], 9) for r in rows if r["threshold"] is not None}
        assert len(thresholds) <= 1, f"{task}: the calibration differs across seeds"
        r0 = rows[0]
        cr = clean_runs[task]
        n = len(cr)
        stopped = sum(1 for r in cr if r["lost_at"] is not None)
        successes = [r for r in cr if r["outcome"] == "success"]
        succ_stopped = sum(1 for r in successes if r["lost_at"] is not None)
        free_success = len(successes) / n
        stop_success = sum(1 for r in cr if r["outcome_stopped"] == "success") / n
        maxima = [r["max_statistic"] for r in cr if r["max_statistic"] is not None]
        print(f"| {task} | {n} | {num(r0['threshold'])} ({r0['threshold_rule']}, "
              f"{r0['folds_kept']} / {len(r0['singular'])}) "
              f"| {num(r0['fold_max_statistic']['median'])} / {num(r0['fold_max_statistic']['max'])} "
              f"| {num(quantile(maxima, 0.5))} / {num(quantile(maxima, 0.9))} / {num(quantile(maxima, 0.99))} "
              f"| {pct(stopped / n)} ({stopped}) | {pct(succ_stopped / len(successes))} "
              f"| {pct(free_success)} / {pct(stop_success)} |")
    print()
    print("| task | fault | runs | AUROC | found lost after / before the fault "
          "| steps to lost median / 90 % | collisions after the fault without / with the stop |")
    print("|---|---|---|---|---|---|---|")
    for task in tasks:
        for fault in FAULTS:
            rs = [r for r in runs[(task, fault)] if r["clean_score"] is not None]
            faulty = [r["score"] for r in rs if r["score"] is not None]
            clean = [r["clean_score"] for r in rs if r["score"] is not None]
            a = auroc(faulty, clean)
            after = [r["lost_at"] - r["at"] + 1 for r in rs
                     if r["lost_at"] is not None and r["lost_at"] >= r["at"]]
            before = sum(1 for r in rs if r["lost_at"] is not None and r["lost_at"] < r["at"])
            free = sum(1 for r in rs if r["collided_free"])
            stop = sum(1 for r in rs if r["collided_stopped"])
            ratio = "" if stop == 0 and free == 0 else (
                f" (∞×)" if stop == 0 else f" ({free / stop:.1f}×)")
            n = len(rs)
            print(f"| {task} | {fault.replace('_', ' ')} | {n} | {num(a, 3)} "
                  f"| {pct(len(after) / n)} / {pct(before / n)} "
                  f"| {num(quantile(after, 0.5), 0)} / {num(quantile(after, 0.9), 0)} "
                  f"| {free} / {stop}{ratio} |")
    print()
    print("The stop at the clean runs' own 1 % level (each seed's runs, read from the runs "
          "without the stop; a reference, not a calibration):")
    print()
    print("| task | seed | level | clean stopped | found lost after the fault: kidnapped / new wall "
          "/ proximeter / camera | steps to lost, medians |")
    print("|---|---|---|---|---|---|")
    for task in tasks:
        for seed, row in zip(seeds, clean_rows[task]):
            at = row["at_clean_level"]
            if at is None:
                continue
            det = " / ".join(pct(f["detected"]) for f in at["faults"])
            delay = " / ".join(num(f["delay_median"], 0) for f in at["faults"])
            print(f"| {task} | {seed} | {num(at['threshold'])} | {pct(at['clean_stopped'])} "
                  f"| {det} | {delay} |")
    print()
    print("The stop at the folds' level plus each margin (`lost_margin`, nats per unit of sensor "
          "weight; the calibrated threshold is the row of the run's margin), read from the runs "
          "without the stop, the seeds pooled (steps to lost: the median of the seeds' medians):")
    print()
    print("| task | margin | threshold | clean stopped | clean successes stopped "
          "| found lost after the fault: kidnapped / new wall / proximeter / camera "
          "| steps to lost, medians | collisions after the fault with the stop (without) |")
    print("|---|---|---|---|---|---|---|---|")
    for task in tasks:
        rows = clean_rows[task]
        per_seed = {}
        for t in tables:
            seed = t["config"]["seed"]
            cr = [r for r in t["clean_runs"] if r["task"] == task]
            fr = {f: [r for r in t["runs"] if r["task"] == task and r["fault"] == f
                      and r["clean_score"] is not None] for f in FAULTS}
            per_seed[seed] = (len(cr), sum(1 for r in cr if r["outcome"] == "success"), fr)
        margins = [m for m, _ in rows[0].get("at_margins", [])]
        for k, m in enumerate(margins):
            ats = [(seed, row["at_margins"][k][1]) for seed, row in zip(seeds, rows)]
            clean = sum(at["clean_stopped"] * per_seed[seed][0] for seed, at in ats)
            n = sum(per_seed[seed][0] for seed, _ in ats)
            succ = sum((at["successes_stopped"] or 0) * per_seed[seed][1] for seed, at in ats)
            ns = sum(per_seed[seed][1] for seed, _ in ats)
            det, delay, coll = [], [], []
            for j, f in enumerate(FAULTS):
                runs_f = sum(len(per_seed[seed][2][f]) for seed, _ in ats)
                d = sum((at["faults"][j]["detected"] or 0) * len(per_seed[seed][2][f])
                        for seed, at in ats)
                det.append(pct(d / runs_f) if runs_f else "-")
                meds = [at["faults"][j]["delay_median"] for _, at in ats
                        if at["faults"][j]["delay_median"] is not None]
                delay.append(num(statistics.median(meds), 0) if meds else "-")
                free = sum(1 for seed, _ in ats for r in per_seed[seed][2][f] if r["collided_free"])
                stop = sum(at["faults"][j]["collisions_stopped"] for _, at in ats)
                coll.append(f"{stop} ({free})")
            hs = {round(at["threshold"], 9) for _, at in ats}
            assert len(hs) == 1, f"{task}: the margin's threshold differs across seeds"
            print(f"| {task} | {m:g} | {num(ats[0][1]['threshold'])} | {pct(clean / n)} "
                  f"| {pct(succ / ns) if ns else '-'} | {' / '.join(det)} | {' / '.join(delay)} "
                  f"| {' / '.join(coll)} |")
    mismatches = sum(r["twin_mismatches"] or 0 for rows in clean_rows.values() for r in rows)
    print()
    print(f"Runs with the stop unlike what their twin without it predicts: {mismatches}.")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
