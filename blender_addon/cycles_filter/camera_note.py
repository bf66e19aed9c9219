"""The camera of each frame, in the EXR header: Blender writes render.stamp_note_text as the
attribute "Note" (even with stamping off), and cycles-filter reprojects a frame with no
Vector pass (motion blur on) by its neighbours' cameras and its depth.

No bpy import at module level: samples/render.py loads this file by path as well."""
import json

PREFIX = "cycles_filter.camera "


def note_text(scene, depsgraph):
    """The note for the frame now evaluated: the camera's matrix_world and its projection at
    the render's size, row-major, and its type (PERSP, ORTHO or PANO: a panoramic camera's
    matrix is a perspective one's, which it does not see by), after PREFIX."""
    cam = scene.camera.evaluated_get(depsgraph)
    r = scene.render
    width = r.resolution_x * r.resolution_percentage // 100
    height = r.resolution_y * r.resolution_percentage // 100
    projection = cam.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=r.pixel_aspect_x,
                                        scale_y=r.pixel_aspect_y)
    return PREFIX + json.dumps({"world": [v for row in cam.matrix_world for v in row],
                                "projection": [v for row in projection for v in row],
                                "type": cam.data.type,
                                # With motion blur Blender writes a Vector pass of zeros, not motions.
                                "motion_blur": bool(r.use_motion_blur)})


def write(scene, depsgraph):
    """Sets this frame's note. Leaves a note of the user's own (returns False)."""
    r = scene.render
    if not scene.camera or (r.use_stamp_note and r.stamp_note_text and not r.stamp_note_text.startswith(PREFIX)):
        return False
    r.use_stamp_note = True
    r.stamp_note_text = note_text(scene, depsgraph)
    return True
