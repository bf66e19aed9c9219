"""A window of frames for an animation: each frame is denoised with the k frames written
either side of it (libfilter's lfSetFilterNeighbour), once the last of them is written; the
last k frames when the render ends. Only the bookkeeping of frames is here; the denoise is
the caller's."""
import sys


def animation_render():
    """Whether Blender renders an animation: `blender -b ... -a` (--render-anim). A still
    (-f) and a render from the UI are denoised frame by frame, as they are written."""
    return any(a in ("-a", "--render-anim") for a in sys.argv)


class FrameWindow:
    """The frames of one render job, by frame number, and which are denoised."""

    def __init__(self, radius):
        self.radius = radius
        self.written = {}  # frame -> path
        self.done = set()

    def neighbours(self, frame):
        """{offset: path} of the frames written within the window of `frame`, stopping at the
        first missing one either way (the Vector passes chain through every frame between)."""
        out = {}
        for step in (-1, 1):
            for d in range(1, self.radius + 1):
                path = self.written.get(frame + step * d)
                if path is None:
                    break
                out[step * d] = path
        return out

    def add(self, frame, path):
        """Records a written frame; returns the frames now ready: the one whose k frames
        after it are written. The last k are left for finish()."""
        self.written[frame] = path
        ready = frame - self.radius
        return [ready] if ready in self.written and ready not in self.done else []

    def finish(self):
        """The frames not denoised yet, in order: at the end of the render."""
        return sorted(f for f in self.written if f not in self.done)
