#!/usr/bin/env bash
# Install, from Debian's packages, what the LCM example and its test need:
# liblcm (library, headers, lcm-gen, lcm-logger), nlohmann-json (reading demo
# sets and golden cases), cmake and a C++ compiler, and iproute2 (the test's
# network namespace). Idempotent: nothing is fetched when all are present.
set -euo pipefail

packages=(
  liblcm-dev liblcm-bin
  nlohmann-json3-dev
  cmake make g++
  iproute2
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep 'install ok installed' >/dev/null; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "lcm-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "lcm-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
