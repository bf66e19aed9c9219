"""Render a cycles-filter sample scene as Cycles multilayer EXRs.

    blender -b --factory-startup --python samples/render.py -- \
        --scene box --res 128 --spp 1,2,4,8,16,32,64 --reference 4096 --out-dir renders/

writes renders/box/box_<N>spp.exr for each N, and renders/box/reference.exr.
`--out FILE.exr --spp N` renders a single file instead; `--save-blend FILE` saves the scene.
Rendering is reproducible: fixed seed, adaptive sampling off.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bpy  # noqa: E402
import scenes  # noqa: E402


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="render.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", required=True, choices=scenes.SCENES)
    p.add_argument("--res", type=int, default=128, help="square resolution in pixels")
    p.add_argument("--width", type=int, help="width, overriding --res")
    p.add_argument("--height", type=int, help="height, overriding --res")
    p.add_argument("--spp", default="16", help="comma-separated sample counts")
    p.add_argument("--reference", type=int, default=0, help="also render a reference at this spp")
    p.add_argument("--out-dir", help="write DIR/<scene>/<scene>_<N>spp.exr")
    p.add_argument("--out", help="single output file (one --spp value)")
    p.add_argument("--no-light-passes", action="store_true",
                   help="only Combined and the Denoising passes")
    p.add_argument("--half", action="store_true", help="write half floats")
    p.add_argument("--save-blend", help="also save the built scene as a .blend")
    p.add_argument("--second-layer", metavar="NAME",
                   help="add a second view layer with this name (spaces allowed)")
    p.add_argument("--stereo", action="store_true", help="render left and right views")
    return p.parse_args(argv)


def render_to(path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    bpy.context.scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    print(f"render.py: wrote {path}", flush=True)


def main():
    args = parse_args()
    scenes.build(args.scene)
    spps = [int(s) for s in args.spp.split(",") if s]
    depth = '16' if args.half else '32'
    scenes.configure_render(spps[0], args.res, light_passes=not args.no_light_passes,
                            float_depth=depth)
    if args.width:
        bpy.context.scene.render.resolution_x = args.width
    if args.height:
        bpy.context.scene.render.resolution_y = args.height
    if args.second_layer:
        src = bpy.context.view_layer
        vl = bpy.context.scene.view_layers.new(args.second_layer)
        for attr in dir(src):
            if attr.startswith("use_pass_"):
                setattr(vl, attr, getattr(src, attr))
        vl.cycles.denoising_store_passes = src.cycles.denoising_store_passes
    if args.stereo:
        bpy.context.scene.render.use_multiview = True
        bpy.context.scene.render.views_format = 'STEREO_3D'
        bpy.context.scene.render.image_settings.views_format = 'MULTIVIEW'
    if args.save_blend:
        bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.save_blend))
    jobs = []
    if args.out:
        jobs.append((spps[0], args.out))
    elif args.out_dir:
        folder = os.path.join(args.out_dir, args.scene)
        jobs += [(n, os.path.join(folder, f"{args.scene}_{n}spp.exr")) for n in spps]
        if args.reference:
            jobs.append((args.reference, os.path.join(folder, "reference.exr")))
    elif not args.save_blend:
        sys.exit("render.py: give --out or --out-dir")
    for n, path in jobs:
        bpy.context.scene.cycles.samples = n
        render_to(path)


main()
