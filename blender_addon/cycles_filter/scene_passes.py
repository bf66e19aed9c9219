"""Which passes a scene needs, from its materials, world and lights; turning on those only."""
import bpy

from . import header_note, window

GLOSSY_NODES = {"ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic", "ShaderNodeBsdfGlass",
                "ShaderNodeBsdfHair", "ShaderNodeBsdfHairPrincipled", "ShaderNodeBsdfToon",
                "ShaderNodeBsdfVelvet", "ShaderNodeBsdfPrincipled"}
TRANSMISSION_NODES = {"ShaderNodeBsdfGlass", "ShaderNodeBsdfRefraction"}
EMISSION_NODES = {"ShaderNodeEmission"}


def _input_used(node, name):
    sock = node.inputs.get(name)
    if sock is None:
        return False
    if sock.is_linked:
        return True
    value = sock.default_value
    try:
        return any(v != 0 for v in value[:3])
    except TypeError:
        return value != 0


def _scan_tree(tree, found, seen):
    if tree is None or tree.name in seen:
        return
    seen.add(tree.name)
    for node in tree.nodes:
        idname = node.bl_idname
        if idname == "ShaderNodeGroup":
            _scan_tree(node.node_tree, found, seen)
            continue
        if idname in GLOSSY_NODES:
            if idname != "ShaderNodeBsdfPrincipled" or _input_used(node, "Specular") or \
                    _input_used(node, "Metallic") or _input_used(node, "Clearcoat"):
                found.add("glossy")
        if idname in TRANSMISSION_NODES:
            found.add("transmission")
        if idname == "ShaderNodeBsdfPrincipled":
            if _input_used(node, "Transmission"):
                found.add("transmission")
            if _input_used(node, "Emission") and _input_used(node, "Emission Strength"):
                found.add("emission")
        if idname in EMISSION_NODES:
            found.add("emission")
        if idname in {"ShaderNodeOutputMaterial", "ShaderNodeOutputWorld"}:
            vol = node.inputs.get("Volume")
            if vol is not None and vol.is_linked:
                found.add("volume")


def scene_features(scene):
    """The kinds of light the scene can produce: diffuse, glossy, transmission, volume,
    emission, environment."""
    found = {"diffuse"}
    seen = set()
    for obj in scene.objects:
        if obj.type == "LIGHT":
            found.add("emission")  # lights seen by the camera land in Emit
        for slot in getattr(obj, "material_slots", []):
            mat = slot.material
            if mat is None:
                continue
            if mat.use_nodes:
                _scan_tree(mat.node_tree, found, seen)
            else:
                found.add("glossy")  # a material without nodes is a diffuse + specular one
    world = scene.world
    if world is not None and not scene.render.film_transparent:
        found.add("environment")
        if world.use_nodes:
            _scan_tree(world.node_tree, found, seen)
    return found


PASSES = {  # feature -> view layer properties (the Denoising Data is always on)
    "diffuse": ("use_pass_diffuse_direct", "use_pass_diffuse_indirect", "use_pass_diffuse_color"),
    "glossy": ("use_pass_glossy_direct", "use_pass_glossy_indirect", "use_pass_glossy_color"),
    "transmission": ("use_pass_transmission_direct", "use_pass_transmission_indirect",
                     "use_pass_transmission_color"),
    "emission": ("use_pass_emit",),
    "environment": ("use_pass_environment",),
}
VOLUME_PASSES = ("use_pass_volume_direct", "use_pass_volume_indirect")


def cycles_has_oidn():
    try:
        import _cycles
        return bool(getattr(_cycles, "with_openimagedenoise", False))
    except ImportError:
        return False


def configure_window(scene, log):
    """A window of frames needs the Vector pass, which Cycles writes only without motion
    blur, and a seed per frame (one noise pattern repeated in every frame cannot be averaged
    away). Returns what it changed; says so where motion blur leaves the frames alone."""
    s = scene.cycles_filter
    if not ((s.temporal == "ONLINE" or s.window > 0) and window.animation_render()):
        return []
    changed = []
    cam = scene.camera.data if scene.camera else None
    followed = ('EQUIRECTANGULAR',) + header_note.FISHEYES
    if scene.render.use_motion_blur and cam and cam.type == 'PANO' and cam.cycles.panorama_type not in followed:
        log("warning: motion blur is on, and Cycles writes no motion into the Vector pass with it; the camera "
            "is a panoramic one whose motion its header note cannot give (only an equirectangular or an "
            "equidistant or equisolid fisheye one's), so each frame is denoised alone: turn motion blur off "
            "for a window of frames")
    elif scene.render.use_motion_blur:
        log("warning: motion blur is on, and Cycles writes no motion into the Vector pass with it: the "
            "frames are reprojected by their cameras (each frame's camera goes into its header note), "
            "which is right for what stands still; turn motion blur off for moving objects")
    for vl in scene.view_layers:
        if vl.use and not vl.use_pass_vector:
            vl.use_pass_vector = True
            changed.append(f"{vl.name}: Vector")
    if not scene.cycles.use_animated_seed:
        scene.cycles.use_animated_seed = True
        changed.append("a seed per frame (Sampling > Advanced > Seed, animated)")
    return changed


def configure(scene, log):
    """Turns on the Denoising Data and the light passes the scene needs, and sets the output
    to OpenEXR multilayer. Logs what it changed."""
    changed = []
    settings = scene.render.image_settings
    if settings.file_format != "OPEN_EXR_MULTILAYER":
        changed.append(f"output format {settings.file_format} -> OPEN_EXR_MULTILAYER")
        settings.file_format = "OPEN_EXR_MULTILAYER"
    if scene.render.engine != "CYCLES":
        return changed
    if scene.cycles.use_denoising and not cycles_has_oidn():
        # Debian's Blender has no Open Image Denoise: with Cycles' own denoising on (the
        # default), every render fails with "Build without OpenImageDenoiser".
        scene.cycles.use_denoising = False
        changed.append("Cycles denoising off (this Blender has no Open Image Denoise; "
                       "cycles-filter denoises instead)")
    features = scene_features(scene)
    for vl in scene.view_layers:
        if not vl.use:
            continue
        if not vl.cycles.denoising_store_passes:
            vl.cycles.denoising_store_passes = True
            changed.append(f"{vl.name}: Denoising Data")
        for feature, props in PASSES.items():
            if feature in features:
                for prop in props:
                    if not getattr(vl, prop):
                        setattr(vl, prop, True)
                        changed.append(f"{vl.name}: {prop[9:]}")
        if "volume" in features:
            for prop in VOLUME_PASSES:
                if not getattr(vl.cycles, prop):
                    setattr(vl.cycles, prop, True)
                    changed.append(f"{vl.name}: {prop[9:]}")
    changed += configure_window(scene, log)
    if changed:
        log("passes for " + ", ".join(sorted(features)) + ": turned on " + "; ".join(changed))
    return changed
