#!/usr/bin/env bash
# The add-on's cost after a render, measured inside Blender: glossy_glass at 1920x1080 and
# 4 spp rendered once without the add-on and once with it (-f 1, as a farm renders a frame).
# Prints Blender's render times and the add-on's own line (load, filter, write, in all).
# Usage: benchmarks/addon_round_trip.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$(cd "$1" && pwd); work=$2
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"; mkdir -p "$work/scripts/addons"
(cd "$work/scripts/addons" && python3 -m zipfile -e "$build/blender_addon/cycles_filter.zip" .)
blender -b --factory-startup --python "$here/../samples/render.py" -- --scene glossy_glass \
    --width 1920 --height 1080 --spp 4 --out "$work/plain.exr" --save-blend "$work/scene.blend" \
    | grep -E "^ Time:|Saved:"
BLENDER_USER_SCRIPTS="$work/scripts" blender -b "$work/scene.blend" --addons cycles_filter \
    -o "$work/frame_####" -F OPEN_EXR_MULTILAYER -f 1 | grep -E "^ Time:|Saved:|cycles-filter"
