#!/usr/bin/env bash
# Quick start, command 2: set everything up, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$DFM_BUILD"
ctest --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
