#!/usr/bin/env bash
# Quick start, command 1: set everything up, then run the modeler on its built-in demo
# scene: renders a preview to build/demo.png, then serves the scene with dfm-server on
# 127.0.0.1:50051 (Ctrl+C stops it). Arguments go to dfm-server (--scene FILE, --listen
# HOST:PORT --token T, --backend B).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
out="${DFM_DEMO_PNG:-$DFM_BUILD/demo.png}"
"$DFM_BUILD/server/tools/dfm-render" -o "$out" --width 1280 --height 720
echo "run: demo scene preview written to $out"
echo "run: connect from Python with:"
echo "       PYTHONPATH=$DFM_ROOT/python_client /usr/bin/python3 -c 'import dfm; c = dfm.connect(\"127.0.0.1:50051\"); print(c.info())'"
exec "$DFM_BUILD/server/tools/dfm-server" "$@"
