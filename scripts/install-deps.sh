#!/usr/bin/env bash
# Installs every Debian package combmap needs. Idempotent: runs `apt-get update` once,
# then installs only what is missing. Run as root (or through sudo).
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git ccache
  # C++ libraries
  libopencv-dev libeigen3-dev libyaml-cpp-dev libboost-dev libboost-filesystem-dev
  libtbb-dev libfmt-dev doctest-dev libcli11-dev nlohmann-json3-dev libnanoflann-dev libsqlite3-dev
  zlib1g-dev libjpeg62-turbo-dev
  # ROS 1 (file-level bags, live publishing, RViz) — found without catkin by cmake/CombmapRos.cmake
  librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libvisualization-msgs-dev
  libstd-msgs-dev libcv-bridge-dev libroscpp-dev libtf2-msgs-dev
  # `combmap review` (docs/review.md): its HTTP server, and the browser its tests drive
  libcpp-httplib-dev chromium
  python3-rosbag python3-roslaunch rosout python3-rostopic python3-rosnode
  python3-visualization-msgs rviz xvfb x11-utils imagemagick
  # combmap batch on a Slurm cluster (the test starts a single-node one)
  slurmctld slurmd slurm-client munge
  # the fuzz targets of the test suite (tests/fuzz): clang++ and its libFuzzer runtime
  clang libclang-rt-14-dev
  # training and reference scripts (Debian's interpreter: /usr/bin/python3)
  python3-torch python3-torchvision python3-onnx python3-opencv python3-numpy python3-yaml
  libopenblas0-pthread
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
