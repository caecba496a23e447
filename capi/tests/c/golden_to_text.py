#!/usr/bin/env python3
"""Writes the golden cases as plain text for the C and C++ tests (no JSON parser in C).

For each CASE.json: OUT/CASE.steps, one line per step:
    n_s obs... finished p_end N p_trajectory... M command...
with "nan" for a missing reading. OUT/cases.txt lists "path/to/CASE.json OUT/CASE.steps".
"""
import json
import pathlib
import sys


def main(golden: pathlib.Path, out: pathlib.Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    cases = sorted(golden.glob("*.json"))
    if not cases:
        sys.exit(f"no golden cases in {golden}")
    listing = []
    for case in cases:
        data = json.loads(case.read_text())
        lines = []
        for obs, exp in zip(data["observations"], data["expected"], strict=True):
            fields = [str(len(obs))]
            fields += ["nan" if v is None else repr(float(v)) for v in obs]
            fields += ["1" if exp["finished"] else "0", repr(exp["p_end"])]
            fields += [str(len(exp["p_trajectory"]))] + [repr(v) for v in exp["p_trajectory"]]
            fields += [str(len(exp["command"]))] + [repr(v) for v in exp["command"]]
            lines.append(" ".join(fields))
        steps = out / (case.stem + ".steps")
        steps.write_text("\n".join(lines) + "\n")
        listing.append(f"{case.resolve()} {steps.resolve()}")
    (out / "cases.txt").write_text("\n".join(listing) + "\n")
    print(f"{len(cases)} golden cases written to {out}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]))
