#!/usr/bin/env bash
# The client for a laptop that models on a remote dfm-server: installs only the client's
# Debian packages (no CGAL, EGL or OSMesa) and builds dfm-gui and the Python stubs into
# build-client/ (cmake -DDFM_BUILD_SERVER=OFF). Arguments, when given, go to dfm-gui,
# which then starts, e.g. ./scripts/client.sh --server host:50051 --token T.
set -euo pipefail
export DFM_CLIENT_ONLY=1
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
echo "client: dfm-gui is $DFM_BUILD/client_gui/dfm-gui; the Python client:"
echo "       PYTHONPATH=$DFM_ROOT/python_client DFM_STUBS_DIR=$DFM_BUILD/python /usr/bin/python3"
if (($# > 0)); then
  exec "$DFM_BUILD/client_gui/dfm-gui" "$@"
fi
