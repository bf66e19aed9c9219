"""Render a cycles-filter sample scene as Cycles multilayer EXRs.

    blender -b --factory-startup --python samples/render.py -- \
        --scene box --res 128 --spp 1,2,4,8,16,32,64 --reference 4096 --out-dir renders/

writes renders/box/box_<N>spp.exr for each N, and renders/box/reference.exr.
`--out FILE.exr --spp N` renders a single file instead; `--save-blend FILE` saves the scene.
`--halves` renders each N as two independent halves of N/2 samples, at sample offsets 0 and
N/2 (Cycles' sample_offset): <scene>_<N>spp_A.exr and _B.exr, together the N-sample budget
(`cycles-filter --halves A B`). Rendering is reproducible: fixed seed, adaptive
sampling off.
"""
import argparse
import math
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
    p.add_argument("--sample-offset", type=int, default=0,
                   help="skip this many samples of the sequence (Cycles' sample_offset)")
    p.add_argument("--seed", type=int, default=0, help="Cycles' seed (with --frames: animated from it)")
    p.add_argument("--motion-blur", action="store_true",
                   help="with --frames: motion blur on (Cycles then writes no Vector pass)")
    p.add_argument("--frames", metavar="A-B",
                   help="render frames A to B of the scene's animation, with the Vector pass (motion "
                        "blur off) and each frame's camera in the header; --out is a pattern such as "
                        "DIR/moving_####.exr")
    p.add_argument("--camera", choices=("perspective", "orthographic", "panoramic", "fisheye", "equisolid",
                                        "mirrorball"),
                   default="perspective",
                   help="the scene camera's projection: orthographic sees as wide as the perspective one "
                        "does 4 m ahead; panoramic is an equirectangular one; fisheye an equidistant one; equisolid an "
                        "equisolid fisheye; mirrorball a mirror ball")
    p.add_argument("--turn", type=float, default=0.0, metavar="DEG",
                   help="with --frames: the camera also turns DEG degrees up and to the side from the "
                        "first frame to the last (a motion that depends on each surface's depth)")
    p.add_argument("--halves", action="store_true",
                   help="render each sample count N as halves A and B of N/2 samples each")
    return p.parse_args(argv)


def set_projection(kind):
    """The scene camera's projection. An orthographic camera sees as wide a view as the
    perspective one does 4 m ahead (the scenes' cameras stand about 4 m from their target); an
    equirectangular one 35 degrees either side and up and down, about as far as the box, a
    fisheye one (equidistant or equisolid, a 23 mm lens on the 36 mm sensor: its circle about
    fills the frame) 90 degrees across,
    and a mirror ball."""
    cam = bpy.context.scene.camera.data
    if kind == "orthographic":
        cam.type = 'ORTHO'
        cam.ortho_scale = 4.0 * cam.sensor_width / cam.lens
    elif kind == "panoramic":
        cam.type = 'PANO'
        cam.cycles.panorama_type = 'EQUIRECTANGULAR'
        cam.cycles.longitude_min, cam.cycles.longitude_max = math.radians(-35), math.radians(35)
        cam.cycles.latitude_min, cam.cycles.latitude_max = math.radians(-35), math.radians(35)
    elif kind in ("fisheye", "equisolid"):
        cam.type = 'PANO'
        cam.cycles.panorama_type = 'FISHEYE_EQUIDISTANT' if kind == "fisheye" else 'FISHEYE_EQUISOLID'
        cam.cycles.fisheye_fov = math.radians(90)
        cam.cycles.fisheye_lens = 23.0
    elif kind == "mirrorball":
        cam.type = 'PANO'
        cam.cycles.panorama_type = 'MIRRORBALL'


def turn_camera(scene, first, last, angle):
    """Keys the camera's rotation: angle / 2 down and to one side at frame `first`, as much up and
    to the other at `last`, in even steps."""
    cam = scene.camera
    start = cam.rotation_euler.copy()
    for frame, s in ((first, -0.5), (last, 0.5)):
        cam.rotation_euler = (start[0] + s * angle, start[1], start[2] + s * angle)
        cam.keyframe_insert("rotation_euler", frame=frame)
    for curve in cam.animation_data.action.fcurves:
        for key in curve.keyframe_points:
            key.interpolation = 'LINEAR'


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
    scenes.configure_render(spps[0], args.res, light_passes=not args.no_light_passes, seed=args.seed,
                            float_depth=depth)
    set_projection(args.camera)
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
    if args.frames:
        render_frames(args)
        return
    jobs = []  # (samples, sample offset, path)
    if args.out:
        jobs += halves(spps[0], args.out) if args.halves else [(spps[0], args.sample_offset, args.out)]
    elif args.out_dir:
        folder = os.path.join(args.out_dir, args.scene)
        for n in spps:
            path = os.path.join(folder, f"{args.scene}_{n}spp.exr")
            jobs += halves(n, path) if args.halves else [(n, args.sample_offset, path)]
        if args.reference:
            jobs.append((args.reference, 0, os.path.join(folder, "reference.exr")))
    elif not args.save_blend:
        sys.exit("render.py: give --out or --out-dir")
    note = add_on_module("header_note")
    for n, offset, path in jobs:
        bpy.context.scene.cycles.samples = n
        bpy.context.scene.cycles.sample_offset = offset
        if args.halves or offset:  # which samples it holds, as the add-on writes for halves
            note.write_samples(bpy.context.scene, offset, n)
        render_to(path)


def add_on_module(name):
    """A module of the add-on (blender_addon/cycles_filter/NAME.py) by its path, without the
    add-on's package (which registers itself with Blender)."""
    import importlib.util
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "blender_addon", "cycles_filter",
                        name + ".py")
    spec = importlib.util.spec_from_file_location("cycles_filter_" + name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def render_frames(args):
    """Frames A-B of the animation at the first --spp, with the Vector pass Cycles writes
    only without motion blur, and a seed per frame: the same seed every frame repeats one
    noise pattern, which a window of frames cannot average away. Each frame's camera goes
    into its header (the add-on's header_note), for --motion-blur's frames without vectors."""
    first, last = (int(v) for v in args.frames.split("-"))
    if not args.out or "#" not in args.out:
        sys.exit("render.py: --frames needs --out with a '#' pattern, such as DIR/moving_####.exr")
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = first, last
    if args.turn:
        turn_camera(scene, first, last, math.radians(args.turn))
    scene.render.use_motion_blur = args.motion_blur  # Cycles writes no Vector pass with it
    bpy.context.view_layer.use_pass_vector = True
    note = add_on_module("header_note")  # each frame's camera, for a render without vectors
    bpy.app.handlers.frame_change_post.append(
        lambda scene, depsgraph=None: note.write_camera(scene, bpy.context.evaluated_depsgraph_get()))
    scene.cycles.use_animated_seed = True
    scene.cycles.samples = int(args.spp.split(",")[0])
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    scene.render.filepath = os.path.abspath(args.out)
    bpy.ops.render.render(animation=True)
    print(f"render.py: wrote frames {first}-{last} as {args.out}", flush=True)


def halves(n, path):
    """The two renders of N/2 samples that share the N-sample budget of `path`."""
    if n < 2 or n % 2:
        sys.exit(f"render.py: --halves needs an even sample count, not {n}")
    stem = path[:-4] if path.endswith(".exr") else path
    return [(n // 2, 0, stem + "_A.exr"), (n // 2, n // 2, stem + "_B.exr")]


main()
