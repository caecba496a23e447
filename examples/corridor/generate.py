#!/usr/bin/env python3
"""Generate the corridor example: demonstrations and a new run, recorded at 10 Hz.

A differential-drive robot drives down a 1 m wide corridor that ends in a wall. Near
the end, the wall on one side disappears: a side corridor opens to the left (or to the
right), and the operator turns into it and stops. Three range sensors (left, right,
front; 4 m range) are simulated by ray casting against the walls, with a little noise.

Deterministic (fixed seeds), Python standard library only:

    python3 examples/corridor/generate.py          # writes next to this script
"""

import math
import random
from pathlib import Path

RATE = 10.0  # Hz
DT = 1.0 / RATE
MAX_RANGE = 4.0  # m
SENSOR_NOISE = 0.02  # m
HALF_WIDTH = 0.5  # m, half the corridor width
OPENING = (4.0, 5.0)  # x range of the side opening; the end wall is at x = 5
TURN_AT = 4.45  # x where the operator starts turning
TURN_RATE = 0.9  # rad/s
STOP_TIME = 1.0  # s standing still at the end of a demonstration


def walls(side):
    """Wall segments ((x1, y1), (x2, y2)); side = +1 opens left, -1 opens right."""
    w, (x0, x1), far = HALF_WIDTH, OPENING, 8.0
    left = [((-1.0, w), (x0, w)), ((x0, w), (x0, far)), ((x1, w), (x1, far))]
    right = [((-1.0, -w), (x1, -w))]
    end = [((x1, -w), (x1, w))]
    back = [((-1.0, -w), (-1.0, w))]
    segments = left + right + end + back
    return [((a, side * b), (c, side * d)) for (a, b), (c, d) in segments]


def ray(segments, x, y, angle):
    """Distance from (x, y) along angle to the nearest wall, at most MAX_RANGE."""
    dx, dy = math.cos(angle), math.sin(angle)
    best = MAX_RANGE
    for (ax, ay), (bx, by) in segments:
        ex, ey = bx - ax, by - ay
        denominator = dx * ey - dy * ex
        if abs(denominator) < 1e-12:
            continue
        t = ((ax - x) * ey - (ay - y) * ex) / denominator  # along the ray
        u = ((ax - x) * dy - (ay - y) * dx) / denominator  # along the wall
        if t > 0.0 and 0.0 <= u <= 1.0:
            best = min(best, t)
    return best


def run(side, speed, seed, stop_time=STOP_TIME):
    """One run: rows of (time, left, right, front, linear, angular)."""
    rng = random.Random(seed)
    segments = walls(side)
    x, y, heading = 0.0, rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.02)
    target = side * math.pi / 2
    phase, phase_time, rows = "corridor", 0.0, []
    exit_time = 2.5 * 0.45 / speed  # the same distance into the side corridor
    for step in range(10_000):
        if phase == "corridor":
            linear = speed
            angular = -1.5 * y - 2.0 * heading
            if x >= TURN_AT:
                phase, phase_time = "turn", 0.0
        if phase == "turn":
            linear, angular = 0.1, side * TURN_RATE
            if side * (target - heading) <= TURN_RATE * DT / 2:
                phase, phase_time = "exit", 0.0
        if phase == "exit":
            centre = 0.5 * (OPENING[0] + OPENING[1])
            linear = speed
            angular = 1.5 * side * (x - centre) - 2.0 * (heading - target)
            if phase_time >= exit_time:
                phase, phase_time = "stop", 0.0
        if phase == "stop":
            linear, angular = 0.0, 0.0
            if phase_time >= stop_time:
                break
        if phase != "stop":  # the operator's hand is not perfectly steady
            linear += rng.gauss(0.0, 0.01)
            angular += rng.gauss(0.0, 0.02)
        readings = [
            ray(segments, x, y, heading + a) + rng.gauss(0.0, SENSOR_NOISE)
            for a in (math.pi / 2, -math.pi / 2, 0.0)
        ]
        readings = [min(max(r, 0.0), MAX_RANGE) for r in readings]
        rows.append([step * DT] + readings + [max(linear, 0.0), angular])
        x += linear * math.cos(heading) * DT
        y += linear * math.sin(heading) * DT
        heading += angular * DT
        phase_time += DT
    return rows


def write(path, header, rows, missing=()):
    """Writes rows as CSV; (row, column) pairs in `missing` are left empty."""
    lines = [",".join(header)]
    for i, row in enumerate(rows):
        fields = [f"{v:.3f}" for v in row]
        for r, c in missing:
            if r == i:
                fields[c] = ""
        lines.append(",".join(fields))
    path.write_text("\n".join(lines) + "\n")


def main():
    here = Path(__file__).resolve().parent
    header = ["time", "left", "right", "front", "linear", "angular"]
    demos = [
        ("left-1", +1, 0.38, 11),
        ("left-2", +1, 0.47, 12),
        ("right-1", -1, 0.40, 21),
        ("right-2", -1, 0.45, 22),
    ]
    for name, side, speed, seed in demos:
        rows = run(side, speed, seed)
        write(here / f"{name}.csv", header, rows)
        print(f"{name}.csv: {len(rows)} samples")
    # A new run to the left at another speed, logged with the sensors only (in the order
    # of the channels); two readings were lost (empty fields): the front sensor
    # mid-corridor, the left one at the opening.
    rows = run(+1, 0.43, 31, stop_time=2.0)
    opening = next(i for i, r in enumerate(rows) if r[1] > 2.0)
    sensors_only = [r[1:4] for r in rows]
    write(here / "run-left.csv", header[1:4], sensors_only, missing=[(40, 2), (opening + 1, 0)])
    print(f"run-left.csv: {len(rows)} steps, left reading missing at step {opening + 1}")


if __name__ == "__main__":
    main()
