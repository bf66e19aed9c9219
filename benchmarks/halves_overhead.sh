#!/usr/bin/env bash
# What rendering a frame as two halves costs against one render of the same samples, in the
# add-on: glossy_glass at 1920x1080 and SPP samples (default 16), rendered with -f 1 (one
# render, denoised after it) and with cycles_filter.render_halves() (two renders of SPP/2,
# sample_offset 0 and SPP/2, denoised as a pair), alternately, ROUNDS times (default 2).
# Prints, per run, the render seconds (Blender's, or the two halves') and the add-on's line.
# Usage: benchmarks/halves_overhead.sh BUILD_DIR WORK_DIR [SPP] [ROUNDS]
set -euo pipefail
build=$(cd "$1" && pwd); work=$2; spp=${3:-16}; rounds=${4:-2}
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"; mkdir -p "$work/scripts/addons"
(cd "$work/scripts/addons" && python3 -m zipfile -e "$build/blender_addon/cycles_filter.zip" .)
blender -b --factory-startup --python "$here/../samples/render.py" -- --scene glossy_glass \
    --width 1920 --height 1080 --spp "$spp" --save-blend "$work/scene.blend" > /dev/null
export BLENDER_USER_SCRIPTS="$work/scripts"
for r in $(seq "$rounds"); do
  echo "round $r: one render of $spp samples"
  /usr/bin/time -f "  process: %e s" blender -b "$work/scene.blend" --addons cycles_filter \
      -o "$work/one_####" -F OPEN_EXR_MULTILAYER -f 1 2>&1 | grep -E "^ Time:|cycles-filter: denoised|process:"
  echo "round $r: two halves of $((spp / 2)) samples"
  /usr/bin/time -f "  process: %e s" blender -b "$work/scene.blend" --addons cycles_filter \
      -o "$work/halves_####" -F OPEN_EXR_MULTILAYER \
      --python-expr "import cycles_filter; cycles_filter.render_halves(animation=False)" 2>&1 |
      grep -E "^ Time:|cycles-filter: (rendered|denoised)|process:"
done
