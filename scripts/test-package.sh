#!/usr/bin/env bash
# Builds the Debian package from a finished build, checks that it installs on this Debian 12
# (apt resolves its dependencies), unpacks it under a temporary prefix and uses it from there:
# the installed CLI finds its plugins and models relative to that prefix, and plugins/example
# builds out of tree against the installed CMake package and runs through `combmap run`.
#   scripts/test-package.sh [BUILD_DIR]     (default build/; ctest runs it as the test "package")
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$src/build}" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
step() { echo "== $*"; }

step "cpack -G DEB"
cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/pkg" >"$work/cpack.log" 2>&1 || { cat "$work/cpack.log"; exit 1; }
deb=$(ls "$work"/pkg/combmap_*.deb)
dpkg-deb --info "$deb" | sed -n 's/^ *\(Package\|Version\|Architecture\|Depends\):/  \1:/p' | cut -c1-200
step "apt-get install --simulate (every dependency resolves on this Debian)"
apt-get install --simulate --no-install-recommends "$deb" >"$work/apt.log" 2>&1 || { cat "$work/apt.log"; exit 1; }
grep -q '^Inst combmap' "$work/apt.log" || { cat "$work/apt.log"; echo "apt would not install combmap"; exit 1; }

step "dpkg -x under $work/root"
dpkg -x "$deb" "$work/root"
prefix=$work/root/usr
combmap=$prefix/bin/combmap
export COMBMAP_PLUGIN_PATH=
unset COMBMAP_MODEL_PATH
"$combmap" version | tee "$work/version.txt"
plugin_dir=$(sed -n 's/^plugin dir: //p' "$work/version.txt" | head -1)
[ "$(realpath -m "$plugin_dir")" = "$(realpath -m "$prefix/lib/combmap/plugins")" ] ||
  { echo "the installed CLI does not look in its own prefix for plugins"; exit 1; }
readelf -d "$combmap" | grep -q 'R\(UN\)\?PATH.*\$ORIGIN' || { echo "bin/combmap has no \$ORIGIN-relative RUNPATH"; exit 1; }
if readelf -d "$combmap" "$prefix"/lib/*.so "$prefix"/lib/combmap/plugins/*.so | grep 'R\(UN\)\?PATH' | grep -F "$build"; then
  echo "an installed file has the build tree in its RUNPATH"; exit 1
fi
"$combmap" inspect gantry.sim >/dev/null
"$combmap" inspect example.dark_spots >/dev/null 2>&1 && { echo "the example plugin should not be in the package"; exit 1; }

step "installed models: combmap detect --detector yolo (models/cell_yolo.onnx from share/combmap)"
"$combmap" dataset export --kind detection --out "$work/data" --set image_width_px=320 --set image_height_px=240 \
  --set days=1 --set max_tiles_per_scan=1 >/dev/null
image=$(ls "$work"/data/detection/images/*/*.png | head -1)
(cd "$work" && "$combmap" detect --detector yolo --scale 67 "$image" --out "$work/det" >/dev/null)
test -s "$work/det/results.json"

step "plugins/example out of tree against the installed package"
cmake -S "$src/plugins/example" -B "$work/example" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release \
  >"$work/example-cmake.log" 2>&1 || { cat "$work/example-cmake.log"; exit 1; }
cmake --build "$work/example" >"$work/example-build.log" 2>&1 || { cat "$work/example-build.log"; exit 1; }
test -f "$work/example/plugins/combmap_plugin_example.so"

step "combmap run with the out-of-tree plugin"
cat >"$work/spots.yaml" <<YAML
version: 1
plugin_path: [example/plugins]
nodes:
  - id: source
    stage: example.synthetic_tiles
    params: {scans: 2, tiles_per_scan: 3}
  - id: spots
    stage: example.dark_spots
    inputs: {tile: source/tile}
  - id: counts
    stage: example.count_csv
    inputs: {detections: spots/detections}
YAML
"$combmap" run "$work/spots.yaml" --quiet --out "$work/run"
grep -q '"status": *"ok"' "$work/run/run_summary.json" || { cat "$work/run/run_summary.json"; exit 1; }
ls "$work/run"
echo "package: OK ($(du -h "$deb" | cut -f1) $(basename "$deb"))"
