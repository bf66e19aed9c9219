#!/usr/bin/env bash
# Renders the small real Cycles EXRs the tests read, with Blender 3.4.1 headless, into $1.
# Skips files already there, so reruns are quick.
set -euo pipefail
out=${1:?usage: render_fixtures.sh OUTDIR}
here=$(cd "$(dirname "$0")" && pwd)
render="$here/../samples/render.py"
mkdir -p "$out"
r() {  # r FILE ARGS...: render one file unless it exists
  local file=$1; shift
  [ -s "$out/$file" ] && return 0
  blender -b --factory-startup --python "$render" -- "$@" --out "$out/$file" >"$out/$file.log" 2>&1 ||
    { cat "$out/$file.log"; exit 1; }
  [ -s "$out/$file" ] || { echo "blender wrote no $out/$file"; cat "$out/$file.log"; exit 1; }
}
rh() {  # rh STEM ARGS...: render STEM_A.exr and STEM_B.exr, the halves of STEM.exr, unless there
  local stem=$1; shift
  [ -s "$out/${stem}_A.exr" ] && [ -s "$out/${stem}_B.exr" ] && return 0
  blender -b --factory-startup --python "$render" -- "$@" --halves --out "$out/$stem.exr" >"$out/$stem.halves.log" 2>&1 ||
    { cat "$out/$stem.halves.log"; exit 1; }
  [ -s "$out/${stem}_B.exr" ] || { echo "blender wrote no $out/${stem}_B.exr"; cat "$out/$stem.halves.log"; exit 1; }
}
r box_4spp.exr --scene box --res 96 --spp 4
r box_16spp.exr --scene box --res 96 --spp 16
r box_reference.exr --scene box --res 96 --spp 1024
r box_1spp.exr --scene box --res 96 --spp 1
r box_64spp.exr --scene box --res 96 --spp 64
r textured_4spp.exr --scene textured --res 96 --spp 4
r textured_16spp.exr --scene textured --res 96 --spp 16
r textured_reference.exr --scene textured --res 96 --spp 1024
r dof_4spp.exr --scene dof --res 96 --spp 4
r dof_16spp.exr --scene dof --res 96 --spp 16
r dof_reference.exr --scene dof --res 96 --spp 1024
r box_half_albedo.exr --scene box --res 96 --spp 4 --half --no-light-passes
r glass_4spp.exr --scene glossy_glass --res 64 --spp 4
r two_layers.exr --scene box --res 64 --spp 4 --second-layer "Back Layer"
r stereo.exr --scene box --res 64 --spp 4 --stereo
r fog_4spp.exr --scene fog --res 64 --spp 4
r interior_4spp.exr --scene interior --res 64 --spp 4
r fog128_16spp.exr --scene fog --res 128 --spp 16  # its beam's edge: light a neighbourhood alone cannot take back
rf() {  # rf PATTERN FIRST LAST ARGS...: render frames FIRST-LAST as PATTERN (#### the frame) unless there
  local pattern=$1 first=$2 last=$3; shift 3
  local last_file=${pattern/\#\#\#\#/$(printf %04d "$last")}
  [ -s "$out/$last_file" ] && return 0
  blender -b --factory-startup --python "$render" -- "$@" --frames "$first-$last" --out "$out/$pattern" \
    >"$out/${pattern%%#*}frames.log" 2>&1 || { cat "$out/${pattern%%#*}frames.log"; exit 1; }
  [ -s "$out/$last_file" ] || { echo "blender wrote no $out/$last_file"; cat "$out/${pattern%%#*}frames.log"; exit 1; }
}
rh fog_4spp --scene fog --res 64 --spp 4
r fog_4spp_seed1_B.exr --scene fog --res 64 --spp 2 --sample-offset 2 --seed 1  # a B half of another seed
r fog_4spp_late_B.exr --scene fog --res 64 --spp 2 --sample-offset 4  # samples 4-5: not B's run
rh box_16spp --scene box --res 96 --spp 16
rf "moving_####.exr" 1 3 --scene moving --res 64 --spp 4
rf "moving_ref_####.exr" 2 2 --scene moving --res 64 --spp 256
rf "static_####.exr" 1 5 --scene box --res 64 --spp 4
rf "static_ref_####.exr" 3 3 --scene box --res 64 --spp 256
rf "moving_blur_####.exr" 1 3 --scene moving --res 64 --spp 4 --motion-blur
rf "moving_ortho_####.exr" 1 3 --scene moving --res 64 --spp 4 --camera orthographic --turn 6
rf "turning_####.exr" 1 5 --scene moving --res 128 --spp 16 --camera orthographic --turn 6  # edges moving across pixels
rf "turning_ref_####.exr" 1 5 --scene moving --res 128 --spp 256 --camera orthographic --turn 6
rf "moving_ortho_blur_####.exr" 1 3 --scene moving --res 48 --spp 2 --camera orthographic --turn 6 --motion-blur
rf "moving_pano_####.exr" 1 3 --scene moving --res 64 --spp 4 --camera panoramic --turn 6
rf "moving_pano_blur_####.exr" 1 3 --scene moving --res 48 --spp 2 --camera panoramic --turn 6 --motion-blur
rf "moving_fisheye_blur_####.exr" 1 3 --scene moving --res 48 --spp 2 --camera fisheye --motion-blur
rf "moving_fisheye_####.exr" 1 3 --scene moving --res 64 --spp 4 --camera fisheye --turn 6
rf "moving_equisolid_####.exr" 1 3 --scene moving --res 64 --spp 4 --camera equisolid --turn 6
rf "moving_mirrorball_blur_####.exr" 1 3 --scene moving --res 48 --spp 2 --camera mirrorball --motion-blur
echo "fixtures in $out"
