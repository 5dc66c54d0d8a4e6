#!/usr/bin/env bash
# Quick start, command 1: set everything up, then run the modeler on its built-in demo
# scene: renders a preview to build/demo.png, starts dfm-server on 127.0.0.1:50051 and,
# when there is a display, dfm-gui against it (closing the window stops both). Without a
# display the server runs in the foreground (Ctrl+C stops it). Arguments go to dfm-server
# (--scene FILE, --listen HOST:PORT --token T, --backend B).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
out="${DFM_DEMO_PNG:-$DFM_BUILD/demo.png}"
"$DFM_BUILD/server/tools/dfm-render" -o "$out" --width 1280 --height 720
echo "run: demo scene preview written to $out"
echo "run: connect from Python with:"
echo "       PYTHONPATH=$DFM_ROOT/python_client /usr/bin/python3 -c 'import dfm; c = dfm.connect(\"127.0.0.1:50051\"); print(c.info())'"
gui="$DFM_BUILD/client_gui/dfm-gui"
if [[ -n "${DISPLAY:-}" && -x "$gui" ]]; then
  listen=127.0.0.1:50051
  args=("$@")
  for ((i = 0; i < ${#args[@]}; ++i)); do
    [[ "${args[i]}" == --listen ]] && listen="${args[i + 1]:-$listen}"
  done
  "$DFM_BUILD/server/tools/dfm-server" "$@" &
  server_pid=$!
  trap 'kill "$server_pid" 2>/dev/null || true' EXIT
  "$gui" --server "$listen" ${DFM_TOKEN:+--token "$DFM_TOKEN"}
else
  exec "$DFM_BUILD/server/tools/dfm-server" "$@"
fi
