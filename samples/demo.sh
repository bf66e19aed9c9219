#!/usr/bin/env bash
# The main job on a bundled sample: install, build, denoise a 16-spp Cycles render of the box
# scene, compare it with its 4096-spp reference, and write the images and the report to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DLIBFILTER_BUILD_TESTS=OFF >/dev/null
cmake --build build -j"$(nproc)"
mkdir -p out
exe=build/tools/cycles-filter/cycles-filter
in=samples/data/box/box_16spp.exr
ref=samples/data/box/reference.exr
$exe "$in" -o out/box_16spp.denoised.exr --reference "$ref" \
     --png out/box_16spp.denoised.png --png-noisy out/box_16spp.noisy.png --view Filmic
$exe "$in" -o out/box_16spp.denoised.exr --reference "$ref" --json -q > out/report.json
echo "wrote out/box_16spp.denoised.exr (open it in Blender), out/*.png and out/report.json"
