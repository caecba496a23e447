#!/usr/bin/env bash
# Tests the Python binding the way a user gets it: libbtr installed by
# scripts/install.sh under build/python/prefix, bindings/python pip-installed into a
# fresh venv, then pytest (golden cases from tests/golden). Also runs
# tests/spec_reference: a second reading of docs/SPEC.md in plain
# Python, checked on the golden cases and compared with the installed `btr replay` on
# generated cases. Extra arguments go to pytest. Ends with "N passed, N failed"
# (pytest's tests run; failures and errors count as failed).
# Usage: scripts/test-python.sh [pytest arguments]
set -euo pipefail
source "$(dirname "$0")/lib.sh"
root="$BTR_ROOT"
work="$BTR_BUILD/python"
prefix="$work/prefix"
venv="$work/venv"

command -v cargo >/dev/null || { echo "$0: cargo is needed to build libbtr" >&2; exit 1; }
if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
  apt-get update && apt-get install -y python3 python3-venv
fi

"$root/scripts/install.sh" "$prefix"
python3 -m venv --clear "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$root/bindings/python" pytest numpy

export BTR_LIBRARY="$prefix/lib/libbtr.so"
export BTR_BIN="$prefix/bin/btr"
cd "$root"
status=0
"$venv/bin/python" -m pytest -q --junitxml="$work/pytest.xml" bindings/python/tests tests/spec_reference "$@" ||
  status=$?
# pytest's counts from its report: tests run (not skipped), and those that failed or erred.
read -r ran bad < <("$venv/bin/python" -c 'import sys, xml.etree.ElementTree as ET
suites = list(ET.parse(sys.argv[1]).getroot().iter("testsuite"))
n = lambda key: sum(int(s.get(key, 0)) for s in suites)
print(n("tests") - n("skipped"), n("failures") + n("errors"))' "$work/pytest.xml" || echo 0 0)
tally "$((ran - bad))" "$bad"
((status == 0 || bad > 0)) || fail "pytest exited with status $status"
summary
