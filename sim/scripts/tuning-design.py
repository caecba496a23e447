#!/usr/bin/env python3
"""Does a better score mean a better robot, across the whole parameter space?

For each task and seed: the paper's parameters and POINTS - 1 others drawn at random
(θ_τ log-uniform in [0.05, 1.2]; θ_I 0 one time in five, else log-uniform in
[1e-14, 1e-2]; α 0 one time in five, else log-uniform in [1e-4, 0.32]; the proximeters'
σ and the camera's σ each the paper's times 2^u, u uniform in [-2, 2]), the same draw
for every task and seed. Each point gets its leave-one-out score S on the task's
training demonstrations (`btr tune --budget 1`: the start's score, SPEC §14.2) and its
closed-loop success over TRIALS trials (`btr-sim eval`, evaluation seed = the seed).
Prints the Spearman rank correlation of -S with success per task and seed, and writes
every point to OUT/design-TASKS-seedsSEEDS.json (sim/results/tuning.md, "Across the
parameter space").

Usage (from the repository root, after `cargo build --release -p btr-sim -p btr-cli`):
  sim/scripts/tuning-design.py --tasks look,go-to-room,complex --seeds 31,32 \
      --points 28 --trials 160 --out DIR [--jobs 2]
A point already done in OUT is not done again (the run can be stopped and resumed).
"""
import argparse, json, math, os, random, re, subprocess, sys, tempfile
from concurrent.futures import ThreadPoolExecutor

from ranks import spearman

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM = os.path.join(ROOT, "target", "release", "btr-sim")
BTR = os.path.join(ROOT, "target", "release", "btr")


def points(count, seed):
    draw = random.Random(seed)
    out = [dict(theta_tau=0.3, theta_i=1e-8, alpha=0.01, prox=1.0, camera=1.0)]
    while len(out) < count:
        out.append(dict(
            theta_tau=10 ** draw.uniform(math.log10(0.05), math.log10(1.2)),
            theta_i=0.0 if draw.random() < 0.2 else 10 ** draw.uniform(-14, -2),
            alpha=0.0 if draw.random() < 0.2 else 10 ** draw.uniform(-4, -0.5),
            prox=2 ** draw.uniform(-2, 2), camera=2 ** draw.uniform(-2, 2)))
    return out


def run(cmd):
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({result.returncode}): {result.stderr.strip()}")
    return result.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", default="look,go-to-room,complex")
    ap.add_argument("--seeds", default="31,32")
    ap.add_argument("--points", type=int, default=28)
    ap.add_argument("--point-seed", type=int, default=2026)
    ap.add_argument("--trials", type=int, default=160)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    for tool in (SIM, BTR):
        if not os.path.exists(tool):
            raise SystemExit(f"{tool} not found: cargo build --release -p btr-sim -p btr-cli first")
    tasks, seeds = a.tasks.split(","), [int(s) for s in a.seeds.split(",")]
    grid = points(a.points, a.point_seed)
    for sub in ("demos", "points", "score", "closed-loop"):
        os.makedirs(os.path.join(a.out, sub), exist_ok=True)

    def item(task, seed, i):
        name = f"{task}-{seed}-{i}"
        demos = os.path.join(a.out, "demos", f"{task}-{seed}.json")
        path = os.path.join(a.out, "points", name + ".json")
        if not os.path.exists(path):
            d = json.load(open(demos))
            p = grid[i]
            d["params"].update(theta_tau=p["theta_tau"], theta_i=p["theta_i"], alpha=p["alpha"])
            for c in d["channels"]:
                if c["kind"] == "sensor":
                    c["sigma"] *= p["prox"] if c.get("group") == "proximeter" else p["camera"]
            json.dump(d, open(path + ".tmp", "w"))
            os.replace(path + ".tmp", path)
        score = os.path.join(a.out, "score", name + ".json")
        if not os.path.exists(score):
            # (the demo set `btr tune` writes is not needed: only its report's start score)
            with tempfile.TemporaryDirectory() as scratch:
                report = json.loads(run([BTR, "tune", path, "--budget", "1", "--json",
                                         "--out", os.path.join(scratch, "tuned.json")]))
            json.dump(report["score"]["start"], open(score + ".tmp", "w"))
            os.replace(score + ".tmp", score)
        cl = os.path.join(a.out, "closed-loop", name + ".txt")
        if not os.path.exists(cl):
            text = run([SIM, "eval", "--task", task, "--demos-file", path,
                        "--trials", str(a.trials), "--seed", str(seed)])
            open(cl + ".tmp", "w").write(text)
            os.replace(cl + ".tmp", cl)

    for task in tasks:
        for seed in seeds:
            demos = os.path.join(a.out, "demos", f"{task}-{seed}.json")
            if not os.path.exists(demos):
                run([SIM, "record", "--task", task, "--record-seed", str(seed), "--output", demos])
    work = [(t, s, i) for t in tasks for s in seeds for i in range(len(grid))]
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        list(pool.map(lambda w: item(*w), work))

    rows = []
    for task, seed, i in work:
        name = f"{task}-{seed}-{i}"
        s = json.load(open(os.path.join(a.out, "score", name + ".json")))
        text = open(os.path.join(a.out, "closed-loop", name + ".txt")).read()
        success = float(re.search(r"success\s+\d+\s+([\d.]+)%", text).group(1)) / 100
        rows.append(dict(task=task, seed=seed, point=i, **grid[i], score=s["value"],
                         surprise=s["surprise"], success=success))
    summary = {}
    print("| task | seed | points | Spearman(-S, success) | success at the lowest S | best success | paper's |")
    print("|---|---|---|---|---|---|---|")
    for task in tasks:
        for seed in seeds:
            rs = [r for r in rows if r["task"] == task and r["seed"] == seed]
            rho = spearman([-r["score"] for r in rs], [r["success"] for r in rs])
            lowest = min(rs, key=lambda r: r["score"])
            summary[f"{task}/{seed}"] = rho
            print(f"| {task} | {seed} | {len(rs)} | {rho:.2f} | {100 * lowest['success']:.1f} % | "
                  f"{100 * max(r['success'] for r in rs):.1f} % | {100 * rs[0]['success']:.1f} % |")
    name = f"design-{'+'.join(tasks)}-seeds{'+'.join(map(str, seeds))}.json"
    json.dump(dict(run=vars(a), points=grid, rows=rows, spearman=summary),
              open(os.path.join(a.out, name), "w"), indent=1)


if __name__ == "__main__":
    main()
