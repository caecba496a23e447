#!/usr/bin/env bash
# Regenerates include/btr.h from capi/src/ffi with cbindgen (through capi/tests/header.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
BTR_UPDATE_HEADER=1 cargo test --quiet -p btr-capi --test header committed_header_is_up_to_date
echo "include/btr.h refreshed"
