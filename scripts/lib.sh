# Shared helpers of the test scripts (sourced).

# The repository root, its golden cases (docs/SPEC.md §12) and the build folder.
BTR_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BTR_GOLDEN="$BTR_ROOT/tests/golden"
BTR_BUILD="${BTR_BUILD:-$BTR_ROOT/build}"
export BTR_ROOT BTR_GOLDEN BTR_BUILD

# apt_need COMMAND PACKAGE...: installs the Debian packages when COMMAND is missing.
apt_need() {
  local cmd="$1"
  shift
  if ! command -v "$cmd" >/dev/null 2>&1; then
    apt_install "$@"
  fi
}

# apt_install PACKAGE...: installs the Debian packages that are not installed yet.
apt_install() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep "install ok installed" >/dev/null || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "installing: ${missing[*]}"
  local sudo=() # root needs none (and a root container may have no sudo)
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  if [ -z "${BTR_APT_UPDATED:-}" ]; then
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    export BTR_APT_UPDATED=1
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# Installs the library once per build folder; prints the prefix.
btr_prefix() {
  local prefix="$BTR_BUILD/prefix"
  "$BTR_ROOT/scripts/install.sh" "$prefix" >&2
  echo "$prefix"
}

# Pass/fail counting shared by the test scripts: every check prints one line
# ("PASS NAME" or "FAIL NAME"), and `summary` prints the closing line
# "N passed, N failed".
BTR_PASSED=0
BTR_FAILED=0

# pass NAME...: counts one passed check.
pass() {
  BTR_PASSED=$((BTR_PASSED + 1))
  echo "PASS $*"
}

# fail NAME...: counts one failed check.
fail() {
  BTR_FAILED=$((BTR_FAILED + 1))
  echo "FAIL $*"
}

# tally PASSED FAILED: adds the counts of checks that a test program ran and
# reported itself (its own PASS/FAIL lines already printed).
tally() {
  BTR_PASSED=$((BTR_PASSED + $1))
  BTR_FAILED=$((BTR_FAILED + $2))
}

# check NAME COMMAND...: runs COMMAND; one passed check when it exits 0, else one failed.
check() {
  local name="$1"
  shift
  if "$@"; then pass "$name"; else fail "$name"; fi
}

# summary: prints "N passed, N failed"; returns non-zero when a check failed or none ran.
summary() {
  echo "$BTR_PASSED passed, $BTR_FAILED failed"
  ((BTR_FAILED == 0 && BTR_PASSED > 0))
}
