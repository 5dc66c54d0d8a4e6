#!/usr/bin/env bash
# Quick start, command 1: set everything up, then run the modeler on its built-in demo
# scene. Until the daemon exists this renders the demo scene to a PNG and prints its path.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
out="${DFM_DEMO_PNG:-$DFM_BUILD/demo.png}"
"$DFM_BUILD/server/tools/dfm-render" -o "$out" --width 1280 --height 720 "$@"
