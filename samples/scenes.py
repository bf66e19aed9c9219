"""Build the cycles-filter test scenes from nothing, inside Blender.

Import from a script run by `blender -b --factory-startup --python ...`:

    import scenes
    scenes.build("box")            # or "textured", "glossy_glass", "dof", "fog", "interior"
    scenes.configure_render(samples=16, resolution=128, light_passes=True)

Every scene is small and deterministic: fixed seed, adaptive sampling off, CPU only.
"""
import math

import bpy

SCENES = ("box", "textured", "glossy_glass", "dof", "fog", "interior", "moving")


def _clear():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras):
        for block in list(coll):
            coll.remove(block)


def _material(name, color=(0.8, 0.8, 0.8), roughness=0.5, metallic=0.0, transmission=0.0,
              emission=None):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Metallic"].default_value = metallic
    bsdf.inputs["Transmission"].default_value = transmission
    if emission is not None:
        bsdf.inputs["Emission"].default_value = (*emission, 1.0)
        bsdf.inputs["Emission Strength"].default_value = 1.0
    return mat


def _plane(name, location, rotation, size, mat):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    obj = bpy.context.active_object
    obj.name = name
    obj.data.materials.append(mat)
    return obj


def _cube(name, location, scale, rotation_z, mat):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location)
    obj = bpy.context.active_object
    obj.name = name
    obj.scale = scale
    obj.rotation_euler[2] = rotation_z
    obj.data.materials.append(mat)
    return obj


def _sphere(name, location, radius, mat):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=location, segments=48,
                                         ring_count=24)
    obj = bpy.context.active_object
    obj.name = name
    bpy.ops.object.shade_smooth()
    obj.data.materials.append(mat)
    return obj


def _area_light(location, size, power):
    bpy.ops.object.light_add(type='AREA', location=location)
    light = bpy.context.active_object
    light.data.size = size
    light.data.energy = power
    return light


def _camera(location, target, lens=35.0):
    bpy.ops.object.camera_add(location=location)
    cam = bpy.context.active_object
    direction = [t - l for t, l in zip(target, location)]
    # Point the camera's -Z axis at the target.
    from mathutils import Vector
    cam.rotation_euler = Vector(direction).to_track_quat('-Z', 'Y').to_euler()
    cam.data.lens = lens
    bpy.context.scene.camera = cam
    return cam


def _world(color, strength):
    world = bpy.data.worlds.get("World") or bpy.data.worlds.new("World")
    bpy.context.scene.world = world
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength


def _cornell_shell(white, red, green):
    _plane("Floor", (0, 0, 0), (0, 0, 0), 2.0, white)
    _plane("Ceiling", (0, 0, 2), (math.pi, 0, 0), 2.0, white)
    _plane("Back", (0, 1, 1), (math.pi / 2, 0, 0), 2.0, white)
    _plane("Left", (-1, 0, 1), (0, math.pi / 2, 0), 2.0, red)
    _plane("Right", (1, 0, 1), (0, -math.pi / 2, 0), 2.0, green)


def build_box():
    """Diffuse Cornell box: soft shadows and colour bleeding, indirect-heavy."""
    white = _material("White", (0.73, 0.73, 0.73), roughness=1.0)
    red = _material("Red", (0.65, 0.05, 0.05), roughness=1.0)
    green = _material("Green", (0.12, 0.45, 0.15), roughness=1.0)
    _cornell_shell(white, red, green)
    _cube("Tall", (-0.33, 0.3, 0.6), (0.55, 0.55, 1.2), 0.3, white)
    _cube("Short", (0.35, -0.25, 0.3), (0.55, 0.55, 0.6), -0.3, white)
    light = _area_light((0, 0, 1.98), 0.5, 60.0)
    light.rotation_euler = (0, 0, 0)
    _camera((0, -3.9, 1.0), (0, 0, 1.0), lens=40.0)
    _world((0.0, 0.0, 0.0), 0.0)


def _checker_material(name, scale, c1, c2):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.9
    checker = nodes.new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = scale
    checker.inputs["Color1"].default_value = (*c1, 1.0)
    checker.inputs["Color2"].default_value = (*c2, 1.0)
    links.new(checker.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def _noise_material(name, scale):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.8
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = scale
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.05, 0.1, 0.4, 1.0)
    ramp.color_ramp.elements[1].color = (0.9, 0.7, 0.2, 1.0)
    links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def build_textured():
    """Textured floor and spheres under a sun and a sky colour: albedo detail to keep."""
    floor = _checker_material("Checker", 8.0, (0.8, 0.8, 0.8), (0.1, 0.1, 0.1))
    _plane("Floor", (0, 0, 0), (0, 0, 0), 8.0, floor)
    _sphere("Noise", (-0.6, 0.3, 0.6), 0.6, _noise_material("Noise", 6.0))
    _sphere("Checker Ball", (0.8, -0.2, 0.45), 0.45, _checker_material("Checker2", 12.0,
                                                                       (0.7, 0.2, 0.1),
                                                                       (0.9, 0.9, 0.8)))
    _cube("Block", (0.2, 1.2, 0.4), (0.8, 0.8, 0.8), 0.6, _material("Grey", (0.5, 0.5, 0.5)))
    bpy.ops.object.light_add(type='SUN', location=(0, 0, 5))
    sun = bpy.context.active_object
    sun.data.energy = 3.0
    sun.data.angle = math.radians(8.0)
    sun.rotation_euler = (math.radians(40), 0, math.radians(30))
    _camera((0.0, -4.0, 2.2), (0, 0.2, 0.4), lens=40.0)
    _world((0.4, 0.5, 0.7), 0.6)


def build_glossy_glass():
    """Glossy floor, glass and metal spheres, in a box lit by an area light."""
    white = _material("White", (0.73, 0.73, 0.73), roughness=1.0)
    red = _material("Red", (0.65, 0.05, 0.05), roughness=1.0)
    green = _material("Green", (0.12, 0.45, 0.15), roughness=1.0)
    _cornell_shell(white, red, green)
    # Make the floor glossy.
    glossy_floor = _material("GlossyFloor", (0.6, 0.6, 0.6), roughness=0.15)
    bpy.data.objects["Floor"].data.materials[0] = glossy_floor
    glass = bpy.data.materials.new("Glass")
    glass.use_nodes = True
    nodes = glass.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    gbsdf = nodes.new("ShaderNodeBsdfGlass")
    gbsdf.inputs["IOR"].default_value = 1.45
    gbsdf.inputs["Roughness"].default_value = 0.0
    glass.node_tree.links.new(gbsdf.outputs["BSDF"], nodes["Material Output"].inputs["Surface"])
    _sphere("Glass", (0.4, -0.2, 0.4), 0.4, glass)
    _sphere("Metal", (-0.4, 0.3, 0.4), 0.4, _material("Metal", (0.9, 0.7, 0.4), roughness=0.25,
                                                     metallic=1.0))
    # A small visible emitter: bright pixels that are light, not fireflies.
    _sphere("Lamp", (-0.7, -0.5, 1.5), 0.06, _material("Lamp", (0.0, 0.0, 0.0), emission=(8.0, 6.0, 3.0)))
    _area_light((0, 0, 1.98), 0.5, 60.0)
    _camera((0, -3.9, 1.0), (0, 0, 1.0), lens=40.0)
    _world((0.0, 0.0, 0.0), 0.0)


def build_dof():
    """Strong depth of field: near spheres blurred over a sharp checker wall and floor.

    Focus is on the wall, 5 m away, at f/1.4; the near spheres at about 1.3 m blur over a
    circle of confusion some 10% of the frame wide. There Cycles' features (albedo, normal,
    depth) are themselves averages over the lens, mixing foreground and background.
    """
    wall = _checker_material("Checker", 12.0, (0.8, 0.8, 0.8), (0.1, 0.1, 0.1))
    _plane("Floor", (0, 2, 0), (0, 0, 0), 12.0, wall)
    _plane("Wall", (0, 2.0, 2.0), (math.pi / 2, 0, 0), 8.0, wall)
    _sphere("Near", (-0.35, -2.2, 0.75), 0.22, _material("Near", (0.8, 0.15, 0.1)))
    _sphere("Near2", (0.4, -1.8, 0.55), 0.25, _material("Near2", (0.75, 0.75, 0.75)))
    _sphere("Focus", (0.6, 1.5, 0.35), 0.35, _material("Focus", (0.1, 0.3, 0.8)))
    _area_light((1.5, -2.0, 3.0), 2.0, 500.0)
    cam = _camera((0.0, -3.5, 0.8), (0, 2.0, 0.7), lens=50.0)
    cam.data.dof.use_dof = True
    cam.data.dof.focus_distance = 5.3
    cam.data.dof.aperture_fstop = 1.4
    _world((0.5, 0.55, 0.6), 0.5)



def _volume_material(name, density):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    vol = nodes.new("ShaderNodeVolumePrincipled")
    vol.inputs["Density"].default_value = density
    mat.node_tree.links.new(vol.outputs["Volume"], nodes["Material Output"].inputs["Volume"])
    return mat


def _point_at(obj, target):
    from mathutils import Vector
    direction = Vector(target) - Vector(obj.location)
    obj.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()


def build_fog():
    """A spotlight beam in a homogeneous volume over a floor, in the dark.

    Most of the light the camera sees is scattered once or twice in the volume: light that
    arrives in rare, bright samples, where the guides (no albedo, normal or depth of the
    volume's own) see nothing.
    """
    _plane("Floor", (0, 0, 0), (0, 0, 0), 10.0, _material("Floor", (0.6, 0.6, 0.6), roughness=1.0))
    _cube("Block", (0.9, 0.6, 0.4), (0.8, 0.8, 0.8), 0.4, _material("Block", (0.7, 0.3, 0.2), roughness=0.8))
    _cube("Fog", (0, 0, 1.5), (5.0, 5.0, 3.0), 0.0, _volume_material("Fog", 0.12))
    bpy.ops.object.light_add(type='SPOT', location=(-0.4, 0.8, 2.9))
    spot = bpy.context.active_object
    spot.data.energy = 1500.0
    spot.data.spot_size = 0.45
    spot.data.spot_blend = 0.2
    spot.data.shadow_soft_size = 0.05
    _point_at(spot, (0.2, 0.3, 0.0))
    _camera((0, -4.0, 1.4), (0, 0.4, 1.0), lens=32.0)
    _world((0.0, 0.0, 0.0), 0.0)


def build_interior():
    """A room lit by the sun through one window: mostly indirect light, and dim.

    The sun lights a patch of floor and wall; the rest of the room sees it only after one or
    more bounces, so at a few samples the noise varies from pixel to pixel by orders of
    magnitude.
    """
    wall = _material("Wall", (0.7, 0.7, 0.68), roughness=1.0)
    floor = _material("Wood", (0.45, 0.3, 0.18), roughness=0.7)
    _cube("Floor", (0, 0, -0.05), (4.2, 4.2, 0.1), 0.0, floor)
    _cube("Ceiling", (0, 0, 2.55), (4.2, 4.2, 0.1), 0.0, wall)
    _cube("Right", (2.05, 0, 1.25), (0.1, 4.2, 2.6), 0.0, wall)
    _cube("Back", (0, 2.05, 1.25), (4.2, 0.1, 2.6), 0.0, wall)
    _cube("Front", (0, -2.05, 1.25), (4.2, 0.1, 2.6), 0.0, wall)
    # The left wall, around a window 1 m wide and 1 m high.
    _cube("LeftLow", (-2.05, 0, 0.4), (0.1, 4.2, 0.8), 0.0, wall)
    _cube("LeftHigh", (-2.05, 0, 2.15), (0.1, 4.2, 0.7), 0.0, wall)
    _cube("LeftA", (-2.05, -1.3, 1.3), (0.1, 1.6, 1.0), 0.0, wall)
    _cube("LeftB", (-2.05, 1.3, 1.3), (0.1, 1.6, 1.0), 0.0, wall)
    _cube("Table", (0.4, 0.9, 0.4), (1.0, 0.6, 0.8), 0.2, _material("Table", (0.2, 0.35, 0.55), roughness=0.6))
    bpy.ops.object.light_add(type='SUN', location=(-4.0, 0.0, 3.0))
    sun = bpy.context.active_object
    sun.data.energy = 6.0
    sun.data.angle = 0.02
    _point_at(sun, (-2.6, 0.5, 2.2))
    _camera((1.7, -1.8, 1.4), (-0.8, 1.0, 0.7), lens=20.0)
    _world((0.05, 0.07, 0.1), 0.5)


def build_moving():
    """An animation, frames 1-8: in the Cornell box, a cube slides from left to right in
    front of the tall block (uncovering what it passed) while the camera pans and rises."""
    build_box()
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 8
    cube = bpy.data.objects["Short"]
    cam = scene.camera
    for frame, t in ((1, 0.0), (8, 1.0)):
        cube.location = (-0.6 + 1.1 * t, -0.35, 0.3)
        cube.keyframe_insert("location", frame=frame)
        cam.location = (-0.25 + 0.5 * t, -3.9, 0.9 + 0.2 * t)
        cam.keyframe_insert("location", frame=frame)
    for obj in (cube, cam):  # the same step every frame
        for curve in obj.animation_data.action.fcurves:
            for key in curve.keyframe_points:
                key.interpolation = 'LINEAR'


BUILDERS = {
    "box": build_box,
    "textured": build_textured,
    "glossy_glass": build_glossy_glass,
    "dof": build_dof,
    "fog": build_fog,
    "interior": build_interior,
    "moving": build_moving,
}


def build(name):
    if name not in BUILDERS:
        raise ValueError(f"unknown scene {name!r}; choose one of {', '.join(SCENES)}")
    _clear()
    BUILDERS[name]()


def configure_render(samples, resolution, light_passes=True, seed=0, float_depth='32'):
    """Cycles, CPU, fixed seed, no adaptive sampling; multilayer EXR with the passes we use."""
    scene = bpy.context.scene
    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    scene.cycles.samples = samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.seed = seed
    scene.cycles.use_animated_seed = False
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 8
    scene.render.resolution_x = resolution
    scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.use_persistent_data = False
    settings = scene.render.image_settings
    settings.file_format = 'OPEN_EXR_MULTILAYER'
    settings.color_depth = float_depth
    settings.exr_codec = 'ZIP'
    vl = bpy.context.view_layer
    vl.use_pass_combined = True
    vl.use_pass_z = True
    vl.use_pass_normal = True
    vl.cycles.denoising_store_passes = True
    for attr in ("use_pass_diffuse_direct", "use_pass_diffuse_indirect", "use_pass_diffuse_color",
                 "use_pass_glossy_direct", "use_pass_glossy_indirect", "use_pass_glossy_color",
                 "use_pass_transmission_direct", "use_pass_transmission_indirect",
                 "use_pass_transmission_color", "use_pass_emit", "use_pass_environment"):
        setattr(vl, attr, light_passes)
    vl.cycles.use_pass_volume_direct = light_passes
    vl.cycles.use_pass_volume_indirect = light_passes
