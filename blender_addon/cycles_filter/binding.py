"""ctypes binding to libfilter's C API (libfilter/include/libfilter/filter.h)."""
import ctypes
import json
import os
import time

LIBRARY_NAMES = ("libfilter.so.0.1", "libfilter.so")


class LibFilterError(RuntimeError):
    """An error reported by libfilter, or a library that cannot be loaded."""


def find_library(preference_path=""):
    """The library to load: the add-on preference, else $LIBFILTER_PATH, else the copy shipped
    inside the add-on, else the system's. A path that was set but does not exist is an error
    (never silently another library)."""
    for source, path in (("the add-on preference", preference_path),
                         ("LIBFILTER_PATH", os.environ.get("LIBFILTER_PATH", ""))):
        if path:
            if os.path.isdir(path):
                for name in LIBRARY_NAMES:
                    if os.path.exists(os.path.join(path, name)):
                        return os.path.join(path, name)
            if not os.path.isfile(path):
                raise LibFilterError(f"libfilter not found: {source} is {path!r}, which does not exist")
            return path
    here = os.path.dirname(os.path.abspath(__file__))
    for name in LIBRARY_NAMES:
        if os.path.exists(os.path.join(here, name)):
            return os.path.join(here, name)
    return LIBRARY_NAMES[0]  # the dynamic loader's search path


class LibFilter:
    def __init__(self, path):
        try:
            lib = ctypes.CDLL(path)
        except OSError as e:
            raise LibFilterError(f"cannot load libfilter from {path!r}: {e}") from None
        vp, cp, i, f, i64 = ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_float, ctypes.c_int64
        sig = {
            "lfGetError": (i, [ctypes.POINTER(cp)]),
            "lfGetVersionString": (cp, []),
            "lfReadPassSet": (vp, [cp, i64]),
            "lfReadPassSetHalves": (vp, [cp, cp, i64]),
            "lfReleasePassSet": (None, [vp]),
            "lfGetPassSetInt": (i, [vp, cp]),
            "lfWritePassSet": (None, [vp, cp]),
            "lfWritePassSetPreview": (None, [vp, cp, i, cp, cp]),
            "lfNewFilter": (vp, [cp]),
            "lfReleaseFilter": (None, [vp]),
            "lfSetFilterPassSet": (None, [vp, vp]),
            "lfSetFilterNeighbour": (None, [vp, i, vp]),
            "lfSetFilterInt": (None, [vp, cp, i]),
            "lfSetFilterFloat": (None, [vp, cp, f]),
            "lfSetFilterString": (None, [vp, cp, cp]),
            "lfCommitFilter": (None, [vp]),
            "lfExecuteFilter": (None, [vp]),
            "lfGetFilterReport": (cp, [vp]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        self.lib, self.path = lib, path
        self.lib.lfGetError(None)
        self._frames = {}  # path -> pass set: the frames a window of frames keeps open
        self._last = None  # online: (path, pass set) of the frame denoised last, with its history

    def version(self):
        return self.lib.lfGetVersionString().decode()

    def check(self):
        msg = ctypes.c_char_p()
        if self.lib.lfGetError(ctypes.byref(msg)) != 0:
            raise LibFilterError(msg.value.decode(errors="replace") if msg.value else "libfilter error")

    def denoise(self, src, dst, filter_type="auto", params=None, png=None, view="Standard"):
        """Denoises the multilayer EXR `src` into `dst` (same layout as the CLI: Combined
        denoised, the original kept as Noisy Image); optionally a PNG preview. Returns the
        filter's report (a dict)."""
        ps = self.lib.lfReadPassSet(src.encode(), 0)
        self.check()
        try:
            return self._denoise(ps, dst, filter_type, params, png, view)
        finally:
            self.lib.lfReleasePassSet(ps)

    def denoise_halves(self, half_a, half_b, whole, dst, filter_type="auto", params=None, png=None,
                       view="Standard"):
        """Two half renders of one frame (sample_offset 0 and N/2): writes their mean, the
        whole render, to `whole`, and its denoised image (filtered with the variance the
        halves measure) to `dst`. Returns the filter's report, with the whole render's write
        time as timings_ms.write_whole."""
        ps = self.lib.lfReadPassSetHalves(half_a.encode(), half_b.encode(), 0)
        self.check()
        try:
            t0 = time.perf_counter()
            self.lib.lfWritePassSet(ps, whole.encode())  # not yet denoised: the whole render as it is
            self.check()
            write_whole = (time.perf_counter() - t0) * 1000.0
            report = self._denoise(ps, dst, filter_type, params, png, view)
            report["timings_ms"]["write_whole"] = write_whole
            return report
        finally:
            self.lib.lfReleasePassSet(ps)

    def denoise_window(self, src, neighbours, dst, filter_type="auto", params=None, png=None, view="Standard"):
        """Denoises `src` as denoise() does, with the frames `neighbours` ({offset: path})
        either side of it in a window of frames. The neighbours' pass sets stay open for the
        next frame's window (what each lends is kept with it); those not named are closed.
        A neighbour that cannot be read is left out, and named in the report's warnings."""
        lib = self.lib
        ps = lib.lfReadPassSet(src.encode(), 0)
        self.check()
        warnings, keep = [], {}
        for offset, path in sorted(neighbours.items()):
            n = self._frames.get(path)
            if n is None:
                n = lib.lfReadPassSet(path.encode(), 0)
                try:
                    self.check()
                except LibFilterError as e:
                    warnings.append(f"frame at offset {offset} left out of the window: {e}")
                    continue
            keep[path] = (offset, n)
        self.close_frames(keep={p for p in keep})
        self._frames.update({p: n for p, (_, n) in keep.items()})
        try:
            report = self._denoise(ps, dst, filter_type, params, png, view,
                                   {offset: n for offset, n in keep.values()})
            for layer in report.get("layers", []):
                layer.setdefault("window", {}).setdefault("warnings", [])[:0] = warnings
            return report
        finally:
            lib.lfReleasePassSet(ps)

    def denoise_online(self, src, previous, dst, filter_type="auto", params=None, png=None, view="Standard"):
        """Denoises `src` as denoise() does, online (params should set "history"): with the
        history of `previous`, the path of the frame before (None: none), kept from this
        binding's own denoise of it, else read from its file (its own samples). Keeps src's
        pass set, and the history its filter makes, for the next frame."""
        lib = self.lib
        ps = lib.lfReadPassSet(src.encode(), 0)
        self.check()
        neighbours, opened, warnings = {}, None, []
        if previous and self._last and self._last[0] == previous:
            neighbours[-1] = self._last[1]
        elif previous:
            opened = lib.lfReadPassSet(previous.encode(), 0)
            try:
                self.check()
                neighbours[-1] = opened
            except LibFilterError as e:
                opened = None
                warnings.append(f"the frame before left out: {e}")
        try:
            report = self._denoise(ps, dst, filter_type, params, png, view, neighbours)
        except Exception:
            lib.lfReleasePassSet(ps)
            raise
        finally:
            if opened:
                lib.lfReleasePassSet(opened)
        self.close_frames()
        self._last = (src, ps)
        for layer in report.get("layers", []):
            layer.setdefault("window", {}).setdefault("warnings", [])[:0] = warnings
        return report

    def close_frames(self, keep=()):
        """Closes the frames a window kept open, but those in `keep`, and the frame online
        denoising kept (unless `keep` names it)."""
        for path in [p for p in self._frames if p not in keep]:
            self.lib.lfReleasePassSet(self._frames.pop(path))
        if self._last and self._last[0] not in keep:
            self.lib.lfReleasePassSet(self._last[1])
            self._last = None

    def _denoise(self, ps, dst, filter_type, params, png, view, neighbours=None):
        lib = self.lib
        flt = None
        try:
            flt = lib.lfNewFilter(filter_type.encode())
            self.check()
            lib.lfSetFilterPassSet(flt, ps)
            for offset, n in (neighbours or {}).items():
                lib.lfSetFilterNeighbour(flt, offset, n)
                self.check()
            for name, value in (params or {}).items():
                if isinstance(value, bool) or isinstance(value, int):
                    lib.lfSetFilterInt(flt, name.encode(), int(value))
                elif isinstance(value, float):
                    lib.lfSetFilterFloat(flt, name.encode(), value)
                else:
                    lib.lfSetFilterString(flt, name.encode(), str(value).encode())
                self.check()
            lib.lfCommitFilter(flt)
            self.check()
            lib.lfExecuteFilter(flt)
            self.check()
            report = json.loads(lib.lfGetFilterReport(flt).decode())
            t0 = time.perf_counter()
            lib.lfWritePassSet(ps, dst.encode())
            self.check()
            report.setdefault("timings_ms", {})["write"] = (time.perf_counter() - t0) * 1000.0
            if png:
                lib.lfWritePassSetPreview(ps, png.encode(), 0, b"denoised", view.encode())
                self.check()
            return report
        finally:
            if flt:
                lib.lfReleaseFilter(flt)


_cache = {}


def load(preference_path=""):
    """The library for these settings, loaded once."""
    path = find_library(preference_path)
    if path not in _cache:
        _cache[path] = LibFilter(path)
    return _cache[path]
