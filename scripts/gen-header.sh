#!/usr/bin/env bash
# Regenerates include/btr.h from src/ffi with cbindgen (through tests/header.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
BTR_UPDATE_HEADER=1 cargo test --quiet --test header committed_header_is_up_to_date
echo "include/btr.h refreshed"
