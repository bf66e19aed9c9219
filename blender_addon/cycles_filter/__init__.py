"""cycles-filter: denoise every Cycles render with libfilter, headless renders included.

Before each render it turns on the passes the scene needs (Denoising Data and the light passes
its materials and world can produce) and sets the output to OpenEXR multilayer; after each
written frame it writes <frame><suffix>.exr next to it (Combined denoised, the original kept as
Noisy Image), and optionally a PNG through the scene's view transform. The render itself is
never touched.

Headless:
    blender -b scene.blend --addons cycles_filter -o //out_#### -f 1
    blender -b scene.blend --addons cycles_filter
        --python-expr "import bpy; bpy.context.scene.cycles_filter.filter = 'atrous'" -a
    (one line)

Animations (-a): each frame is denoised with the Window (2) frames either side of it
(window.py), reprojected through the Vector pass the add-on turns on, once they are written;
the last ones when the render ends. Window 0 denoises each frame alone:
    blender -b scene.blend --addons cycles_filter
        --python-expr "import bpy; bpy.context.scene.cycles_filter.window = 0" -a

Two halves (halves.py): each frame rendered as two renders of half its samples, whose
difference gives the filter each pixel's variance:
    blender -b scene.blend --addons cycles_filter -o //out_####
        --python-expr "import cycles_filter; cycles_filter.render_halves()"
"""
bl_info = {
    "name": "cycles-filter denoiser",
    "author": "cycles-filter",
    "version": (0, 0, 0),  # written from CMake's project version when the add-on is packaged
    "blender": (3, 4, 0),
    "location": "Properties > Render > cycles-filter",
    "description": "Denoise Cycles renders with libfilter after every render (CPU, no OIDN needed)",
    "category": "Render",
}

import os
import resource
import sys
import time

import bpy
from bpy.app.handlers import persistent

from . import binding, halves, header_note, scene_passes, window

FILTERS = [
    ("auto", "Auto", "Per light layer, a filter sized to the noise measured in it"),
    ("atrous", "A-Trous", "Edge-avoiding a-trous wavelet filter with variance guidance"),
    ("separable", "Separable Bilateral", "Fast separable cross-bilateral filter"),
    ("bilateral", "Bilateral", "Full cross-bilateral filter (slow, reference)"),
    ("manifold", "Manifold", "Depth-layered filtering, keeps foreground and background apart"),
    ("regression", "Regression", "Per-pixel linear fit of the light on albedo, normal and depth (NFOR-like)"),
]


def log(msg):
    print(f"cycles-filter: {msg}", flush=True)


def log_error(msg):
    print(f"cycles-filter: error: {msg}", file=sys.stderr, flush=True)
    print(f"cycles-filter: error: {msg}", flush=True)


class CyclesFilterPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__
    library_path: bpy.props.StringProperty(
        name="libfilter path", subtype="FILE_PATH",
        description="libfilter.so to use (empty: $LIBFILTER_PATH, else the copy in the add-on)")

    def draw(self, context):
        self.layout.prop(self, "library_path")


class CyclesFilterSettings(bpy.types.PropertyGroup):
    enabled: bpy.props.BoolProperty(name="Denoise after render", default=True)
    filter: bpy.props.EnumProperty(name="Filter", items=FILTERS, default="auto")
    strength: bpy.props.FloatProperty(
        name="Strength", default=1.0, min=0.0, soft_max=4.0,
        description="Auto: scales the measured noise the filter is sized to")
    suffix: bpy.props.StringProperty(name="Suffix", default=".denoised",
                                     description="Output: <frame><suffix>.exr next to the render")
    write_png: bpy.props.BoolProperty(name="PNG preview", default=False,
                                      description="Also write <frame><suffix>.png through the view transform")
    window: bpy.props.IntProperty(
        name="Window", default=2, min=0, max=8,
        description="Animations (blender -b ... -a): denoise each frame with this many frames either side of "
                    "it, reprojected through the Vector pass (turned on, with a seed per frame); 0: each "
                    "frame alone")
    temporal: bpy.props.EnumProperty(
        name="Frames", default="WINDOW",
        items=(("WINDOW", "Window", "each frame once the Window's frames after it are written, with those either "
                                    "side of it"),
               ("ONLINE", "Online", "each frame as soon as it is written, with the history of the frames before "
                                    "it: less gain, no wait")),
        description="Animations (blender -b ... -a): how a frame's neighbours are used")


# Online's history, in frames: as cycles-filter --temporal online (docs/temporal.md measures it).
ONLINE_HISTORY = 2


def uses_frames(scene):
    """Whether an animation render denoises each frame with others: a window or online."""
    s = scene.cycles_filter
    return s.enabled and (s.temporal == "ONLINE" or s.window > 0) and window.animation_render()


def preferences():
    addon = bpy.context.preferences.addons.get(__name__)
    return addon.preferences if addon else None


def output_paths(src, settings):
    base = src[:-4] if src.lower().endswith(".exr") else src
    return base + settings.suffix + ".exr", base + settings.suffix + ".png"


def filter_arguments(scene, frame):
    """What a denoise of `frame` takes from the scene: the library, the filter, its
    parameters, the denoised file and the PNG preview (or None) beside the frame, the view."""
    settings = scene.cycles_filter
    prefs = preferences()
    lib = binding.load(prefs.library_path if prefs else "")
    dst, png = output_paths(frame, settings)
    params = {"strength": float(settings.strength)} if settings.filter == "auto" else {}
    view = scene.view_settings.view_transform
    if view not in {"Standard", "Filmic", "Filmic Log", "Raw", "False Color"}:
        view = "Standard"
    return lib, settings.filter, params, dst, png if settings.write_png else None, view


def denoise_file(scene, src):
    """Denoises one written frame with the scene's settings; raises LibFilterError."""
    if not os.path.exists(src):
        raise binding.LibFilterError(f"{src}: no such file")
    if scene.render.image_settings.file_format != "OPEN_EXR_MULTILAYER" and not src.lower().endswith(".exr"):
        raise binding.LibFilterError(f"{src}: not an OpenEXR multilayer render")
    lib, filter_type, params, dst, png, view = filter_arguments(scene, src)
    t0 = time.perf_counter()
    report = lib.denoise(src, dst, filter_type, params, png, view)
    log_report(f"denoised {src} -> {dst} ({filter_type})", report, t0)
    return dst


def denoise_halves(scene, half_a, half_b, whole):
    """Writes the whole render of two halves (their mean) and its denoised image beside it,
    filtered with the variance they measure; raises LibFilterError."""
    lib, filter_type, params, dst, png, view = filter_arguments(scene, whole)
    t0 = time.perf_counter()
    report = lib.denoise_halves(half_a, half_b, whole, dst, filter_type, params, png, view)
    variance = ", ".join(sorted({l.get("variance", "") for l in report.get("layers", [])} - {""})) or "none"
    log_report(f"denoised halves {half_a} + {half_b} -> {whole} and {dst} ({filter_type}, variance: {variance})",
               report, t0)
    return dst


def denoise_in_window(scene, src, neighbours):
    """Denoises one frame of an animation with its neighbours ({offset: path}); raises
    LibFilterError."""
    lib, filter_type, params, dst, png, view = filter_arguments(scene, src)
    params = dict(params, window=int(scene.cycles_filter.window))
    t0 = time.perf_counter()
    report = lib.denoise_window(src, neighbours, dst, filter_type, params, png, view)
    used = [l.get("window", {}) for l in report.get("layers", [])]
    frames = sorted({n["offset"] for w in used for n in w.get("frames", [])})
    what = f"frames {', '.join(f'{d:+d}' for d in frames)}" if frames else "alone"
    log_frames(f"denoised {src} -> {dst} ({filter_type}, window: {what}", bool(frames), report, t0)
    return dst


def denoise_online(scene, src, previous):
    """Denoises one frame of an animation online, with the history of the frame before
    (`previous`, its path; None for the first); raises LibFilterError."""
    lib, filter_type, params, dst, png, view = filter_arguments(scene, src)
    params = dict(params, history=ONLINE_HISTORY)
    t0 = time.perf_counter()
    report = lib.denoise_online(src, previous, dst, filter_type, params, png, view)
    used = any(l.get("window", {}).get("used") for l in report.get("layers", []))
    log_frames(f"denoised {src} -> {dst} ({filter_type}, online: {'frame -1' if used else 'first frame'}", used,
               report, t0)
    return dst


def log_frames(what, used, report, t0):
    """Logs a denoise with other frames: `what` (its parenthesis left open), ", by the cameras"
    where `used` frames were reprojected so, and the window's warnings."""
    layers = report.get("layers", [])
    by_camera = used and any(l.get("window", {}).get("motion") == "camera" for l in layers)
    log_report(what + (", by the cameras" if by_camera else "") + ")", report, t0)
    for layer in layers:
        for w in layer.get("window", {}).get("warnings", []):
            log(f"warning: {layer.get('name')}: {w}")


def log_report(what, report, t0):
    """Logs a denoise: where its time went since t0, Blender's peak memory, the warnings."""
    total = (time.perf_counter() - t0) * 1000.0
    ms = report.get("timings_ms", {})
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Blender's, ours included
    whole = f"whole render written in {ms['write_whole']:.0f} ms, " if "write_whole" in ms else ""
    log(f"{what}: {whole}load {ms.get('load', 0):.0f} ms, filter {ms.get('filter', 0):.0f} ms, "
        f"write {ms.get('write', 0):.0f} ms, {total:.0f} ms in all; peak memory {peak:.0f} MiB")
    for layer in report.get("layers", []):
        for w in layer.get("warnings", []):
            log(f"warning: {layer.get('name')}: {w}")


def render_halves(animation=None, scene=None):
    """Renders the scene's frames (an animation: its frame range; a still: the current frame)
    as two halves each, and writes the whole render and its denoised image per frame. For
    `blender -b ... --python-expr "import cycles_filter; cycles_filter.render_halves()"`;
    `animation` defaults to True when the scene's frame range has several frames. A sample
    count that cannot be halved is logged as an error, and nothing is rendered."""
    scene = scene or bpy.context.scene
    if animation is None:
        animation = scene.frame_end > scene.frame_start

    def denoise(a, b, whole):
        try:
            denoise_halves(scene, a, b, whole)
        except Exception as e:  # the halves are kept as rendered
            log_error(f"denoising halves {a} + {b} failed: {e} (the halves are kept as rendered)")

    try:
        halves.render_halves(scene, animation, denoise, lambda s: scene_passes.configure(s, log), log)
    except ValueError as e:
        log_error(str(e))


_render_started = [0.0]


def written_frame(scene):
    """The file Blender just wrote for this frame. frame_path() is right for animations and
    for -f renders; a still written by the UI's render (write_still) goes to the output path
    itself, with the extension added. The newest one written since the render began wins."""
    r = scene.render
    base = bpy.path.abspath(r.filepath)
    candidates = [r.frame_path(frame=scene.frame_current), base]
    if r.use_file_extension and not base.lower().endswith(".exr"):
        candidates.append(base + ".exr")
    fresh = [p for p in candidates if os.path.isfile(p) and os.path.getmtime(p) >= _render_started[0] - 1.0]
    return max(fresh, key=os.path.getmtime) if fresh else candidates[0]


_window = [None]  # the animation's FrameWindow while a render with a window runs
_online = [None]  # online: {"frame": the last frame written, "path": its file} while such a render runs


def denoise_ready(scene, frames):
    """Denoises frames of the window, each with the neighbours written; the render is kept
    as written where one fails."""
    w = _window[0]
    for f in frames:
        w.done.add(f)
        src = w.written[f]
        try:
            denoise_in_window(scene, src, w.neighbours(f))
        except Exception as e:
            log_error(f"denoising {src} failed: {e} (the render is kept as Blender wrote it)")


@persistent
def on_render_init(scene, *args):
    _render_started[0] = time.time()
    online = scene.cycles_filter.temporal == "ONLINE"
    if uses_frames(scene) and online and _online[0] is None:
        _online[0] = {"frame": None, "path": None}
    elif uses_frames(scene) and not online and _window[0] is None:
        _window[0] = window.FrameWindow(scene.cycles_filter.window)
    try:
        if scene.cycles_filter.enabled:
            scene_passes.configure(scene, log)
    except Exception as e:  # never break the render
        log_error(f"could not configure passes: {e}")


@persistent
def on_frame_change(scene, *args):
    """An animation denoised with a window or online under motion blur: each frame's camera
    into its header, now that the frame is evaluated (render_pre still sees the last frame's
    camera).
    Blender's Vector pass holds zeros with motion blur, and the library reprojects by the
    cameras instead."""
    if uses_frames(scene) and scene.render.use_motion_blur:
        try:
            if not header_note.write_camera(scene, bpy.context.evaluated_depsgraph_get()):
                log("warning: the render's stamp note is the scene's own: no camera written, so frames "
                    "under motion blur are denoised alone")
        except Exception as e:  # never break the render
            log_error(f"could not write the camera note: {e}")


@persistent
def on_render_write(scene, *args):
    if not scene.cycles_filter.enabled or halves.active[0]:  # halves: denoised as a pair
        return
    src = written_frame(scene)
    if _window[0] is not None:
        denoise_ready(scene, _window[0].add(scene.frame_current, src))
        return
    if _online[0] is not None:
        last = _online[0]
        previous = last["path"] if last["frame"] == scene.frame_current - 1 else None
        _online[0] = {"frame": scene.frame_current, "path": src}
        try:
            denoise_online(scene, src, previous)
        except Exception as e:
            log_error(f"denoising {src} failed: {e} (the render is kept as Blender wrote it)")
        return
    try:
        denoise_file(scene, src)
    except binding.LibFilterError as e:
        log_error(f"{e} (the render is kept as Blender wrote it)")
    except Exception as e:
        log_error(f"denoising {src} failed: {e} (the render is kept as Blender wrote it)")


@persistent
def on_render_end(scene, *args):
    """The frames a window still holds when the render ends: the last k of the animation
    (all of them if it was cancelled first)."""
    w = _window[0]
    if w is None and _online[0] is None:
        return
    try:
        if w is not None:
            denoise_ready(scene, w.finish())
    finally:
        _window[0] = _online[0] = None
        try:  # what the window kept open goes back
            binding.load(preferences().library_path if preferences() else "").close_frames()
        except binding.LibFilterError:
            pass


class CYCLES_FILTER_OT_denoise(bpy.types.Operator):
    """Denoise an existing Cycles multilayer EXR, or the scene's rendered frame range"""
    bl_idname = "cycles_filter.denoise"
    bl_label = "Denoise EXR"
    bl_options = {"REGISTER"}

    filepath: bpy.props.StringProperty(subtype="FILE_PATH", description="Multilayer EXR to denoise")
    frame_range: bpy.props.BoolProperty(
        name="Frame range", default=False,
        description="Denoise the scene's output for every frame from start to end")

    def execute(self, context):
        scene = context.scene
        if self.frame_range:
            files = [scene.render.frame_path(frame=f) for f in range(scene.frame_start, scene.frame_end + 1)]
        elif self.filepath:
            files = [bpy.path.abspath(self.filepath)]
        else:
            self.report({"ERROR"}, "cycles-filter: give a file, or choose Frame range")
            return {"CANCELLED"}
        failed = 0
        for i, src in enumerate(files):
            try:
                denoise_file(scene, src)
            except Exception as e:
                failed += 1
                log_error(str(e))
                self.report({"ERROR"}, f"cycles-filter: {e}")
        if failed == len(files):
            return {"CANCELLED"}
        self.report({"INFO"}, f"cycles-filter: denoised {len(files) - failed} of {len(files)} file(s)")
        return {"FINISHED"}

    def invoke(self, context, event):
        if self.frame_range:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}


class RENDER_PT_cycles_filter(bpy.types.Panel):
    bl_label = "cycles-filter"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"

    @classmethod
    def poll(cls, context):
        return context.scene.render.engine == "CYCLES"

    def draw_header(self, context):
        self.layout.prop(context.scene.cycles_filter, "enabled", text="")

    def draw(self, context):
        s = context.scene.cycles_filter
        col = self.layout.column()
        col.active = s.enabled
        col.prop(s, "filter")
        if s.filter == "auto":
            col.prop(s, "strength")
        col.prop(s, "suffix")
        col.prop(s, "write_png")
        col.prop(s, "temporal")
        col.prop(s, "window")
        row = self.layout.row()
        row.operator(CYCLES_FILTER_OT_denoise.bl_idname, text="Denoise EXR...")
        op = row.operator(CYCLES_FILTER_OT_denoise.bl_idname, text="Denoise Frames")
        op.frame_range = True


CLASSES = (CyclesFilterPreferences, CyclesFilterSettings, CYCLES_FILTER_OT_denoise, RENDER_PT_cycles_filter)
HANDLERS = ((bpy.app.handlers.render_init, on_render_init),
            (bpy.app.handlers.render_pre, on_render_init),
            (bpy.app.handlers.render_write, on_render_write),
            (bpy.app.handlers.render_complete, on_render_end),
            (bpy.app.handlers.render_cancel, on_render_end),
            (bpy.app.handlers.frame_change_post, on_frame_change))


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.cycles_filter = bpy.props.PointerProperty(type=CyclesFilterSettings)
    for handlers, fn in HANDLERS:
        # An add-on enabled twice (a reload) must not denoise every frame twice.
        for old in [h for h in handlers if getattr(h, "__name__", "") == fn.__name__
                    and getattr(h, "__module__", "") == fn.__module__]:
            handlers.remove(old)
        handlers.append(fn)
    try:  # say now, not at the first render, if the library cannot be found
        prefs = preferences()
        lib = binding.load(prefs.library_path if prefs else "")
        log(f"libfilter {lib.version()} from {lib.path}")
    except Exception as e:
        log_error(str(e))


def unregister():
    for handlers, fn in HANDLERS:
        for old in [h for h in handlers if getattr(h, "__name__", "") == fn.__name__
                    and getattr(h, "__module__", "") == fn.__module__]:
            handlers.remove(old)
    del bpy.types.Scene.cycles_filter
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
