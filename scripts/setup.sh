#!/usr/bin/env bash
# Installs the Debian packages dfm needs (only the missing ones; through sudo when not
# root), then configures and builds into build/. Sourced by run.sh and test.sh; safe to
# run again: a second run installs nothing and rebuilds only what changed.
# DFM_CLIENT_ONLY=1 (what scripts/client.sh sets) installs and builds the client only:
# dfm-gui and the Python client, into build-client/, without the server's libraries.
set -euo pipefail

DFM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DFM_CLIENT_ONLY="${DFM_CLIENT_ONLY:-0}"
if [[ "$DFM_CLIENT_ONLY" == 1 ]]; then
  DFM_BUILD="${DFM_BUILD:-$DFM_ROOT/build-client}"
else
  DFM_BUILD="${DFM_BUILD:-$DFM_ROOT/build}"
fi

# Why each one is here: README.md, "Dependencies".
DFM_PACKAGES=(
  cmake g++ make pkg-config          # toolchain
  libglm-dev                         # vector math; also the C++ side of the GLSL library
  nlohmann-json3-dev                 # scene files
  libstb-dev                         # PNG encode/decode
  libturbojpeg0-dev                  # JPEG encoding of interactive frames
  libgl-dev libegl-dev               # GL core headers (glcorearb.h), EGL
  libegl1-mesa-dev libegl-mesa0      # Mesa's EGL: device and surfaceless platforms
  libgl1-mesa-dri                    # llvmpipe, the software renderer without a GPU
  libosmesa6 libosmesa6-dev          # OSMesa backend (loaded with dlopen)
  libgrpc++-dev libprotobuf-dev      # the daemon's API (gRPC, health, reflection)
  protobuf-compiler protobuf-compiler-grpc  # protoc and its C++/Python gRPC plugins
  python3 python3-grpcio python3-protobuf   # the Python client `dfm` (Debian's /usr/bin/python3)
  python3-numpy python3-pil          # its arrays and images
  libcgal-dev libgmp-dev libmpfr-dev # meshes: CGAL Mesh_3 export, AABB-tree import, PMP checks
  libgtest-dev googletest            # tests
  python3-pytest                     # the Python client's tests
  openssl                            # test_tls.py makes its certificate with openssl req
  libglfw3-dev libimgui-dev          # dfm-gui: window and input; Dear ImGui (static, GLFW + GL3 backends)
  libglx-mesa0                       # dfm-gui: GLX on Mesa (llvmpipe) for its window
  xvfb                               # gui_test: a real X server without a display
)

# The client's share of the list: no CGAL, EGL, OSMesa, JSON library, tests or Xvfb.
DFM_CLIENT_PACKAGES=(
  cmake g++ make pkg-config          # toolchain
  libglm-dev                         # dfm-gui's camera math
  libstb-dev libturbojpeg0-dev       # dfm-gui decodes the streamed PNG and JPEG frames
  libgl-dev                          # GL headers for the window
  libgrpc++-dev libprotobuf-dev      # the API
  protobuf-compiler protobuf-compiler-grpc  # protoc and its C++/Python gRPC plugins
  python3 python3-grpcio python3-protobuf python3-numpy python3-pil  # the Python client
  libglfw3-dev libimgui-dev          # dfm-gui: window and input; Dear ImGui
  libglx-mesa0 libgl1-mesa-dri       # GL for its window on Mesa (a vendor's driver does too)
)
if [[ "$DFM_CLIENT_ONLY" == 1 ]]; then
  DFM_PACKAGES=("${DFM_CLIENT_PACKAGES[@]}")
fi

dfm_install_packages() {
  local missing=()
  for p in "${DFM_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]} == 0)); then
    echo "setup: all ${#DFM_PACKAGES[@]} Debian packages present"
    return
  fi
  local sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  echo "setup: installing ${missing[*]}"
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

dfm_build() {
  local jobs
  jobs="$(nproc 2>/dev/null || echo 2)"
  local server=ON
  [[ "$DFM_CLIENT_ONLY" == 1 ]] && server=OFF
  cmake -S "$DFM_ROOT" -B "$DFM_BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDFM_BUILD_SERVER="$server"
  cmake --build "$DFM_BUILD" -j "$jobs"
}

dfm_install_packages
dfm_build
