#!/usr/bin/env bash
# A build of one plugin configures (docs/writing-a-plugin.md, "build and test just your plugin"):
# `-DCOMBMAP_PLUGINS=<one plugin>` generates the CLI and that plugin and no other plugin, since the
# CLI links libraries only. Usage: one_plugin_configure_test.sh SOURCE_DIR PLUGIN
set -euo pipefail
source_dir=$1
plugin=$2
build_dir=$(mktemp -d)
trap 'rm -rf "$build_dir"' EXIT
if ! cmake -S "$source_dir" -B "$build_dir" -G Ninja -DCOMBMAP_PLUGINS="$plugin" -DCOMBMAP_BUILD_TESTS=OFF \
     -DCOMBMAP_BUILD_BENCH=OFF > "$build_dir/configure.log" 2>&1; then
  cat "$build_dir/configure.log"
  echo "FAIL: -DCOMBMAP_PLUGINS=$plugin does not configure"
  exit 1
fi
targets=$(ninja -C "$build_dir" -t targets all)
for wanted in "bin/combmap:" "combmap_plugin_${plugin}.so:"; do
  if ! grep -q "$wanted" <<<"$targets"; then
    echo "FAIL: -DCOMBMAP_PLUGINS=$plugin has no target $wanted"
    exit 1
  fi
done
others=$(grep -o 'combmap_plugin_[a-z_]*\.so:' <<<"$targets" | sort -u | grep -v "^combmap_plugin_${plugin}\.so:" || true)
if [[ -n "$others" ]]; then
  echo "FAIL: -DCOMBMAP_PLUGINS=$plugin also builds: $others"
  exit 1
fi
echo "ok: -DCOMBMAP_PLUGINS=$plugin configures the CLI and that plugin only"
