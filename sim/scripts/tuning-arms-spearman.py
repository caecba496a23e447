#!/usr/bin/env python3
"""Spearman rank correlation of -score with closed-loop success across the arms of the
tuning study, per task, with and without the poor arm (sim/results/tuning.md).

Usage: sim/scripts/tuning-arms-spearman.py sim/results/tuning-closed-loop.json
"""
import json, sys
d = json.load(open(sys.argv[1]))
def ranks(x):
    order = sorted(range(len(x)), key=lambda i: x[i])
    r = [0.0] * len(x); i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and x[order[j + 1]] == x[order[i]]: j += 1
        for k in range(i, j + 1): r[order[k]] = (i + j) / 2
        i = j + 1
    return r
def spearman(a, b):
    ra, rb = ranks(a), ranks(b); n = len(a)
    ma, mb = sum(ra) / n, sum(rb) / n
    cov = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    va = sum((x - ma) ** 2 for x in ra) ** .5; vb = sum((y - mb) ** 2 for y in rb) ** .5
    return cov / (va * vb) if va and vb else float('nan')
for task in dict.fromkeys(a['task'] for a in d['arms']):
    rows = [a for a in d['arms'] if a['task'] == task]
    no_poor = [a for a in rows if a['arm'] != 'poor']
    f = lambda rs: spearman([-a['score'] for a in rs], [a['success'] for a in rs])
    print(f"{task}: {f(rows):.2f} ({len(rows)} rows), without the poor arm {f(no_poor):.2f} ({len(no_poor)})")
