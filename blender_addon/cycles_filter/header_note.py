"""The note cycles-filter writes into a render's EXR header: Blender writes
render.stamp_note_text as the attribute "Note" (even with stamping off). After PREFIX it holds
one JSON object with
- the frame's camera (write_camera): cycles-filter reprojects a frame with no Vector pass
  (motion blur on) by its neighbours' cameras and its depth;
- which of the frame's samples the render holds (write_samples): the seed and the sample
  offset of each of two halves of one budget, which cycles-filter refuses to take for one
  render's halves where they are not.

No bpy import at module level: samples/render.py loads this file by path as well."""
import json

PREFIX = "cycles_filter "
OLD_PREFIX = "cycles_filter.camera "  # the camera note of earlier versions, replaced as ours
LIMIT = 511  # the characters of stamp_note_text that Blender keeps


def _rounded(x, digits):
    """x with every float to `digits` significant digits (Blender's matrices are single
    precision), whole numbers without a fraction: short enough for the note."""
    if isinstance(x, float):
        v = float("%.*g" % (digits, x))
        return int(v) if v.is_integer() else v
    if isinstance(x, list):
        return [_rounded(v, digits) for v in x]
    if isinstance(x, dict):
        return {k: _rounded(v, digits) for k, v in x.items()}
    return x


def _ours(text):
    return text.startswith(PREFIX) or text.startswith(OLD_PREFIX)


def _fields(text):
    """The JSON object of a note of ours ({} if it does not parse)."""
    body = text[len(PREFIX):] if text.startswith(PREFIX) else text[len(OLD_PREFIX):]
    try:
        fields = json.loads(body)
    except ValueError:
        return {}
    return fields if isinstance(fields, dict) else {}


def _merge(scene, fields):
    """Sets the note's `fields`, keeping its others. Leaves a note of the user's own (returns
    False)."""
    r = scene.render
    text = r.stamp_note_text if r.use_stamp_note else ""
    if text and not _ours(text):
        return False
    note = _fields(text) if text else {}
    note.update(fields)
    for digits in (7, 6, 5, 4):  # as many as fit in the note
        out = PREFIX + json.dumps(_rounded(note, digits), separators=(",", ":"))
        if len(out) <= LIMIT:
            break
    r.use_stamp_note = True
    r.stamp_note_text = out
    return True


def camera_fields(scene, depsgraph):
    """The frame now evaluated's camera: its matrix_world and its projection at the render's
    size, row-major, and its type (PERSP, ORTHO or PANO: a panoramic camera's matrix is a
    perspective one's, which it does not see by; its panorama type and range, or a fisheye's
    field of view, lens and sensor, go beside it)."""
    cam = scene.camera.evaluated_get(depsgraph)
    r = scene.render
    width = r.resolution_x * r.resolution_percentage // 100
    height = r.resolution_y * r.resolution_percentage // 100
    projection = cam.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=r.pixel_aspect_x,
                                        scale_y=r.pixel_aspect_y)
    fields = {"world": [v for row in cam.matrix_world for v in row],
              "projection": [v for row in projection for v in row],
              "type": cam.data.type,
              # With motion blur Blender writes a Vector pass of zeros, not motions.
              "motion_blur": bool(r.use_motion_blur)}
    if cam.data.type == 'PANO':
        c = cam.data.cycles
        pano = {"type": c.panorama_type}
        if c.panorama_type in FISHEYES:
            pano["fov"] = c.fisheye_fov
            if c.panorama_type == 'FISHEYE_EQUISOLID':
                pano["lens"] = c.fisheye_lens
                pano["sensor"] = list(fisheye_sensor(cam.data, width * r.pixel_aspect_x, height * r.pixel_aspect_y))
        else:
            pano["longitude"] = [c.longitude_min, c.longitude_max]
            pano["latitude"] = [c.latitude_min, c.latitude_max]
        fields["panorama"] = pano
    return fields


# The panoramas whose motion libfilter follows from the note (camera_motion.h), besides an
# equirectangular one.
FISHEYES = ('FISHEYE_EQUIDISTANT', 'FISHEYE_EQUISOLID')


def fisheye_sensor(data, x, y):
    """The sensor (width, height in millimetres) an equisolid fisheye spans across an image of
    aspect x : y, as Cycles fits it to the camera's sensor: the sensor's width across the wider
    side (AUTO), or the side its fit names, the other side in proportion."""
    if data.sensor_fit == 'AUTO':
        horizontal, size = x > y, data.sensor_width
    elif data.sensor_fit == 'HORIZONTAL':
        horizontal, size = True, data.sensor_width
    else:
        horizontal, size = False, data.sensor_height
    return (size, size * y / x) if horizontal else (size * x / y, size)


def write_camera(scene, depsgraph):
    """Sets this frame's camera in the note. False where there is no camera, or the note is
    the user's own."""
    return bool(scene.camera) and _merge(scene, camera_fields(scene, depsgraph))


def write_samples(scene, offset, count):
    """Sets in the note which samples the next render holds: `count` samples from `offset` of
    the sequence the scene's seed gives (animated or not). False where the note is the user's
    own."""
    c = scene.cycles
    return _merge(scene, {"samples": {"seed": int(c.seed), "animated_seed": bool(c.use_animated_seed),
                                      "offset": int(offset), "count": int(count)}})
