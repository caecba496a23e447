#!/usr/bin/env python3
"""Spearman rank correlation of -score with closed-loop success across the arms of the
tuning study, per task, with and without the poor arm (sim/results/tuning.md).

Usage: sim/scripts/tuning-arms-spearman.py sim/results/tuning-closed-loop.json
"""
import json, sys

from ranks import spearman
d = json.load(open(sys.argv[1]))
for task in dict.fromkeys(a['task'] for a in d['arms']):
    rows = [a for a in d['arms'] if a['task'] == task]
    no_poor = [a for a in rows if a['arm'] != 'poor']
    f = lambda rs: spearman([-a['score'] for a in rs], [a['success'] for a in rs])
    print(f"{task}: {f(rows):.2f} ({len(rows)} rows), without the poor arm {f(no_poor):.2f} ({len(no_poor)})")
