#!/usr/bin/env bash
# Renders every sample scene at a ladder of sample counts and a 4096-spp reference:
#   samples/render_ladder.sh OUTDIR [RES]  ->  OUTDIR/<scene>/<scene>_<N>spp.exr, reference.exr
# (the layout `cycles-filter bench` reads). SCENES="box fog" picks scenes. The animation
# `moving` (8 frames, a seed per frame) goes to OUTDIR/moving/moving_<N>spp_####.exr at 4 and
# 16 spp with reference_####.exr at REF_SPP (4096; about 16 minutes at 128 px on 2 cores);
# ANIMATION=0 leaves it out.
set -euo pipefail
out=${1:?usage: render_ladder.sh OUTDIR [RES]}
res=${2:-128}
here=$(cd "$(dirname "$0")" && pwd)
for scene in ${SCENES:-box textured glossy_glass dof fog interior}; do
  echo "rendering $scene ..."
  blender -b --factory-startup --python "$here/render.py" -- --scene "$scene" --res "$res" \
    --spp 1,2,4,8,16,32,64 --reference 4096 --out-dir "$out" > "$out.$scene.log" 2>&1 ||
    { tail -20 "$out.$scene.log"; exit 1; }
done
[ "${ANIMATION:-1}" = 0 ] && exit 0
echo "rendering moving (8 frames) ..."
for spp in 4 16 "${REF_SPP:-4096}"; do
  name=moving_${spp}spp_; [ "$spp" = "${REF_SPP:-4096}" ] && name=reference_
  blender -b --factory-startup --python "$here/render.py" -- --scene moving --res "$res" --spp "$spp" \
    --frames 1-8 --out "$out/moving/${name}####.exr" > "$out.moving.log" 2>&1 ||
    { tail -20 "$out.moving.log"; exit 1; }
done
