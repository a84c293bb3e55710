#!/usr/bin/env bash
# Installs every Debian package frontel's build, tests, demo and benchmarks need.
# Idempotent: packages already present are skipped, and apt-get runs only when
# something is missing. Run as root (or with sudo available).
#   scripts/setup.sh          install what is missing
#   scripts/setup.sh --list   print the package list, one a line (the
#                             setup-closure test checks the build against it)
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config git clang-format ccache
  # fuzzing (./frontel bench fuzz): clang and libFuzzer with the sanitizer runtimes
  clang libclang-rt-14-dev
  # LCM (1.3.1 on Debian 12: no CMake config, pkg-config needs glib's .pc)
  liblcm-dev liblcm-bin liblcm-java libglib2.0-dev
  # lcm-spy and the Java type jar
  default-jdk-headless libjchart2d-java
  # maths, images, config
  libeigen3-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev
  # frontel-tsdf's checkpoints
  libzstd-dev
  # procman: HMAC-SHA256 over orders
  libssl-dev
  # headless rendering (EGL; Mesa llvmpipe where there is no GPU)
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri
  # physics, collision, kinematics, planning, mapping, meshes, robot model
  libbullet-dev libfcl-dev libccd-dev liborocos-kdl-dev liboctomap-dev libassimp-dev liburdfdom-dev
  # OMPL: its CMake config links boost serialization, filesystem and system and ODE by path
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev libode-dev
  # comparison benchmarks (TBB: bench_tsdf holds Open3D's TBB to its thread count)
  libopen3d-dev libtbb-dev
  # frontel-camera: Kinect v1 through libfreenect (its fakenect replay library, in libfreenect0.5,
  # comes with it), OpenNI2 devices and .oni files
  libfreenect-dev libopenni2-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # isolated networks, fault injection (the chaos bench: nftables, pgrep, jq), headless GUI checks
  iproute2 nftables util-linux procps jq xvfb x11-apps x11-utils imagemagick
  # frontel-foxglove: three.js for the built-in page; node + npm run the real Foxglove
  # clients of its tests (npm packages below); headless Chromium for the page's test
  libjs-three nodejs npm chromium
)

case "${1:-}" in
  "") ;;
  --list) printf '%s\n' "${PACKAGES[@]}"; exit 0 ;;
  *) echo "usage: scripts/setup.sh [--list]" >&2; exit 2 ;;
esac

missing=()
for p in "${PACKAGES[@]}"; do
  # A Node.js that ships its own npm (NodeSource's nodejs conflicts with
  # Debian's npm package) already gives what the npm package would.
  if [ "$p" = npm ] && command -v npm >/dev/null 2>&1; then continue; fi
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "frontel setup: all ${#PACKAGES[@]} packages present"
else
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "frontel setup: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "frontel setup: done"
fi

# The npm packages of the foxglove tests (test/node/package-lock.json: the
# @foxglove/ws-protocol client, @foxglove/schemas, @mcap/core, ajv, ws), into
# test/node/node_modules (ignored by git); the tests fetch nothing.
node_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/test/node"
if [ ! -f "$node_dir/node_modules/.package-lock.json" ] ||
   [ "$node_dir/package-lock.json" -nt "$node_dir/node_modules/.package-lock.json" ]; then
  echo "frontel setup: npm ci in $node_dir"
  npm ci --prefix "$node_dir" --no-audit --no-fund --loglevel=error
else
  echo "frontel setup: npm packages of test/node present"
fi
