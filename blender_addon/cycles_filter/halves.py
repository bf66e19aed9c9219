"""Rendering each frame as two halves of its sample budget, and denoising them as one.

Cycles renders samples [0, N/2) with sample_offset 0 and [N/2, N) with sample_offset N/2: two
renders of independent noise which together are a render of all N samples. libfilter measures each
pixel's variance from them. A render handler cannot start a render, so this is an entry
point that renders the frames in turn, headless too:

    blender -b scene.blend --addons cycles_filter -o //out_#### \\
        --python-expr "import cycles_filter; cycles_filter.render_halves()"

For each frame it writes <frame>_A.exr and <frame>_B.exr (the halves), <frame>.exr (the whole
render, their mean, as Blender would have written it) and <frame><suffix>.exr (denoised).
"""
import time

import bpy

from . import header_note

# True while render_halves renders: the add-on's render_write handler leaves the halves alone.
active = [False]


def frames_of(scene, animation):
    return list(range(scene.frame_start, scene.frame_end + 1, scene.frame_step)) if animation else [scene.frame_current]


def render_half(scene, path, samples, offset, log):
    """One half: `samples` samples from `offset`, written to `path`, with its seed and offset
    in its header's note (where the note is not the user's own); returns its seconds."""
    scene.cycles.samples = samples
    scene.cycles.sample_offset = offset
    scene.render.filepath = path
    if not header_note.write_samples(scene, offset, samples):
        log("warning: the render's stamp note is the scene's own: the halves' seeds and offsets are not "
            "written into their headers, so cycles-filter cannot tell halves of two seeds apart")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - t0


def render_frame(scene, frame, n, output, denoise, log):
    """Renders `frame` as its two halves of n/2 samples, named after the frame's file under
    the scene's `output` path, then has `denoise(a, b, whole)` write the rest."""
    scene.frame_set(frame)
    scene.render.filepath = output  # each half's render set it to the half's file
    whole = scene.render.frame_path(frame=frame)
    stem = whole[:-4] if whole.lower().endswith(".exr") else whole
    a, b = stem + "_A.exr", stem + "_B.exr"
    ta = render_half(scene, a, n // 2, 0, log)
    tb = render_half(scene, b, n // 2, n // 2, log)
    log(f"rendered frame {frame} as two halves of {n // 2} samples: {ta:.2f} s + {tb:.2f} s")
    denoise(a, b, whole)


def render_halves(scene, animation, denoise, configure, log):
    """Renders the frames (the scene's range, or the current frame) as halves; restores the
    scene's samples, offset, output path and stamp note after, whatever happens. Raises
    ValueError, before any render, for a sample count that cannot be halved."""
    n = scene.cycles.samples
    if n < 2 or n % 2:
        raise ValueError(f"two halves need an even sample count of 2 or more, not {n}")
    r = scene.render
    saved = (n, scene.cycles.sample_offset, r.filepath, scene.frame_current, r.use_stamp_note, r.stamp_note_text)
    configure(scene)
    active[0] = True
    try:
        for f in frames_of(scene, animation):
            render_frame(scene, f, n, saved[2], denoise, log)
    finally:
        active[0] = False
        scene.cycles.samples, scene.cycles.sample_offset, r.filepath = saved[:3]
        r.use_stamp_note, r.stamp_note_text = saved[4:]
        scene.frame_set(saved[3])
