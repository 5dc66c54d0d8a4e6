#!/usr/bin/env bash
# Installs the Debian packages dfm needs (only the missing ones; through sudo when not
# root), then configures and builds into build/. Sourced by run.sh and test.sh; safe to
# run again: a second run installs nothing and rebuilds only what changed.
set -euo pipefail

DFM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DFM_BUILD="${DFM_BUILD:-$DFM_ROOT/build}"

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
  cmake -S "$DFM_ROOT" -B "$DFM_BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo
  cmake --build "$DFM_BUILD" -j "$jobs"
}

dfm_install_packages
dfm_build
