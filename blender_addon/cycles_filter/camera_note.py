"""The camera of each frame, in the EXR header: Blender writes render.stamp_note_text as the
attribute "Note" (even with stamping off), and cycles-filter reprojects a frame with no
Vector pass (motion blur on) by its neighbours' cameras and its depth.

No bpy import at module level: samples/render.py loads this file by path as well."""
import json

PREFIX = "cycles_filter.camera "
LIMIT = 511  # the characters of stamp_note_text that Blender keeps


def _rounded(values, digits):
    """The values to `digits` significant digits (Blender's matrices are single precision),
    whole numbers without a fraction: short enough for the note."""
    out = []
    for v in values:
        x = float("%.*g" % (digits, v))
        out.append(int(x) if x.is_integer() else x)
    return out


def note_text(scene, depsgraph):
    """The note for the frame now evaluated: the camera's matrix_world and its projection at
    the render's size, row-major, and its type (PERSP, ORTHO or PANO: a panoramic camera's
    matrix is a perspective one's, which it does not see by; its panorama type and range go
    beside it), after PREFIX."""
    cam = scene.camera.evaluated_get(depsgraph)
    r = scene.render
    width = r.resolution_x * r.resolution_percentage // 100
    height = r.resolution_y * r.resolution_percentage // 100
    projection = cam.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=r.pixel_aspect_x,
                                        scale_y=r.pixel_aspect_y)
    world = [v for row in cam.matrix_world for v in row]
    matrix = [v for row in projection for v in row]
    c = cam.data.cycles
    for digits in (7, 6, 5, 4):  # as many as fit in the note
        note = {"world": _rounded(world, digits), "projection": _rounded(matrix, digits), "type": cam.data.type,
                # With motion blur Blender writes a Vector pass of zeros, not motions.
                "motion_blur": bool(r.use_motion_blur)}
        if cam.data.type == 'PANO':
            note["panorama"] = {"type": c.panorama_type,
                                "longitude": _rounded([c.longitude_min, c.longitude_max], digits),
                                "latitude": _rounded([c.latitude_min, c.latitude_max], digits)}
        text = PREFIX + json.dumps(note, separators=(",", ":"))
        if len(text) <= LIMIT:
            break
    return text


def write(scene, depsgraph):
    """Sets this frame's note. Leaves a note of the user's own (returns False)."""
    r = scene.render
    if not scene.camera or (r.use_stamp_note and r.stamp_note_text and not r.stamp_note_text.startswith(PREFIX)):
        return False
    r.use_stamp_note = True
    r.stamp_note_text = note_text(scene, depsgraph)
    return True
