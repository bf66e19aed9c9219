#!/usr/bin/env python3
"""The Blender add-on in the real Blender 3.4.1, headless.

usage: test_addon.py ADDON_ZIP CYCLES_FILTER SCRATCH_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import unittest
import ast
import zipfile

ZIP, EXE, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
SCRIPTS = os.path.join(WORK, "scripts")

# A factory-startup scene made small, with none of our passes configured and PNG output.
SCENE = """
import bpy, sys
s = bpy.context.scene
s.render.engine = 'CYCLES'
s.cycles.device = 'CPU'
s.cycles.samples = int(sys.argv[-2])
s.cycles.use_adaptive_sampling = False
s.cycles.seed = 3
s.render.resolution_x = s.render.resolution_y = 64
s.render.resolution_percentage = 100
s.frame_end = 2
bpy.data.objects['Cube'].rotation_euler[2] = 0.5
bpy.data.objects['Cube'].keyframe_insert('rotation_euler', frame=1)
bpy.data.objects['Cube'].rotation_euler[2] = 0.8
bpy.data.objects['Cube'].keyframe_insert('rotation_euler', frame=2)
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
"""


def blender(*args, env=None, timeout=300):
    e = dict(os.environ, BLENDER_USER_SCRIPTS=SCRIPTS)
    e.update(env or {})
    return subprocess.run(["blender", "-b", *args], capture_output=True, text=True, env=e, timeout=timeout)


def channels(path):
    r = subprocess.run(["iinfo", "-v", path], capture_output=True, text=True, check=True)
    line = next(l for l in r.stdout.splitlines() if "channel list:" in l)
    return [c.strip().split(" (")[0] for c in line.split("channel list:")[1].split(",")]


def relmse(path, ref):
    r = subprocess.run([EXE, "--compare", path, "--reference", ref, "--json"], capture_output=True,
                       text=True, check=True)
    return json.loads(r.stdout)["metrics"]["relmse"]


def w(name):
    return os.path.join(WORK, name)


class Addon(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(os.path.join(SCRIPTS, "addons"))
        with zipfile.ZipFile(ZIP) as z:  # installed as Blender installs a zip
            z.extractall(os.path.join(SCRIPTS, "addons"))
        for spp, name in ((4, "scene.blend"), (1024, "reference.blend")):
            r = subprocess.run(["blender", "-b", "--factory-startup", "--python-expr", SCENE, "--",
                                str(spp), w(name)], capture_output=True, text=True, timeout=300)
            assert os.path.exists(w(name)), r.stdout + r.stderr
        # The reference: the same scene at 1024 spp, as a plain EXR, without the add-on.
        r = blender(w("reference.blend"), "-o", w("ref_####"), "-F", "OPEN_EXR", "--python-expr",
                    "import bpy; bpy.context.scene.cycles.use_denoising = False", "-f", "1")
        assert os.path.exists(w("ref_0001.exr")), r.stdout + r.stderr

    def test_version_is_the_librarys(self):
        # bl_info's version is written from CMake's project version, as the library's is.
        with zipfile.ZipFile(ZIP) as z:
            tree = ast.parse(z.read("cycles_filter/__init__.py").decode())
        info = next(n.value for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "bl_info")
        version = ast.literal_eval(info)["version"]
        help_text = subprocess.run([EXE, "--help"], capture_output=True, text=True).stdout
        self.assertIn("libfilter %d.%d.%d" % version, help_text)
        self.assertNotEqual(version, (0, 0, 0))

    def test_single_frame_is_denoised(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("one_####"), "-f", "1")
        out = r.stdout + r.stderr
        self.assertEqual(r.returncode, 0, out)
        self.assertIn("OPEN_EXR_MULTILAYER", out)  # says it switched the format
        self.assertTrue(os.path.exists(w("one_0001.exr")), out)
        self.assertTrue(os.path.exists(w("one_0001.denoised.exr")), out)
        noisy, den = channels(w("one_0001.exr")), channels(w("one_0001.denoised.exr"))
        self.assertTrue(set(noisy) <= set(den), set(noisy) - set(den))
        self.assertIn("ViewLayer.Noisy Image.R", den)
        self.assertLess(relmse(w("one_0001.denoised.exr"), w("ref_0001.exr")),
                        relmse(w("one_0001.exr"), w("ref_0001.exr")))

    def test_animation_every_frame(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("anim_####"), "-a")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        for f in (1, 2):
            self.assertTrue(os.path.exists(w(f"anim_000{f}.denoised.exr")), r.stdout)
            self.assertIn(f"denoised {w(f'anim_000{f}.exr')}", r.stdout)

    def animation(self, name, expr):
        """An -a render of scene.blend with the add-on, as NAME_####, after `expr`; its log."""
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w(f"{name}_####"), "--python-expr", expr, "-a")
        out = r.stdout + r.stderr
        self.assertEqual(r.returncode, 0, out)
        return out

    def test_animation_with_a_window_of_frames(self):
        # An -a render of frames 1-3 with a window of 1: the Vector pass and a seed per frame
        # turned on, each frame denoised once its next frame is written (the last when the
        # render ends), with the frames either side of it.
        expr = "import bpy; s = bpy.context.scene; s.frame_end = 3; s.cycles_filter.window = 1"
        out = self.animation("win", expr)
        self.assertIn("ViewLayer: Vector", out)
        self.assertIn("a seed per frame", out)
        self.assertIn("ViewLayer.Vector.X", channels(w("win_0001.exr")))
        for f, frames in ((1, "+1"), (2, "-1, +1"), (3, "-1")):
            self.assertIn(f"denoised {w(f'win_000{f}.exr')} -> {w(f'win_000{f}.denoised.exr')} (auto, window: frames {frames})",
                          out)
        # Frame 1 is denoised after frame 2 is written, not before.
        self.assertLess(out.index("Saved: '" + w("win_0002.exr")), out.index(f"denoised {w('win_0001.exr')}"))
        self.assertNotIn("error", out)

    def test_an_animation_online(self):
        # Online: each frame denoised as soon as it is written, with the history of the one
        # before (frame 1 has none); the Vector pass and a seed per frame turned on.
        expr = "import bpy; s = bpy.context.scene; s.frame_end = 3; s.cycles_filter.temporal = 'ONLINE'"
        out = self.animation("online", expr)
        self.assertIn("ViewLayer: Vector", out)
        for f, what in ((1, "first frame"), (2, "frame -1"), (3, "frame -1")):
            self.assertIn(f"denoised {w(f'online_000{f}.exr')} -> {w(f'online_000{f}.denoised.exr')} (auto, online: {what})",
                          out)
        # Each frame is denoised before the next is rendered.
        self.assertLess(out.index(f"denoised {w('online_0001.exr')}"), out.index("Saved: '" + w("online_0002.exr")))
        self.assertNotIn("error", out)

    def test_a_window_under_motion_blur_reprojects_by_the_cameras(self):
        # Motion blur on: Blender's Vector pass holds zeros, so each frame's camera goes into its
        # header, and the window reprojects by the cameras (the camera turns here).
        # Tilted off the axes, every entry of its matrix has all its digits: the note still fits
        # the 511 characters Blender keeps of it.
        expr = ("import bpy; s = bpy.context.scene; s.frame_end = 3; s.cycles_filter.window = 1; "
                "s.render.use_motion_blur = True; c = s.camera; c.rotation_euler[0] += 0.0123; "
                "c.rotation_euler[1] += 0.0234; c.location[0] += 0.0345; "
                "c.keyframe_insert('rotation_euler', frame=1); c.rotation_euler[2] += 0.05; "
                "c.keyframe_insert('rotation_euler', frame=3)")
        out = self.animation("blur", expr)
        self.assertIn("frames are reprojected by their cameras", out)
        notes = []
        for f in (1, 2, 3):
            info = subprocess.run(["iinfo", "-v", w(f"blur_000{f}.exr")], capture_output=True, text=True).stdout
            note = next(l for l in info.splitlines() if l.strip().startswith("Note:"))
            self.assertIn('cycles_filter {\\"world\\":[', note)
            self.assertIn('motion_blur\\":true}', note)  # whole
            notes.append(note)
        self.assertEqual(len(set(notes)), 3)  # a camera per frame, as it turns
        self.assertIn(f"denoised {w('blur_0002.exr')} -> {w('blur_0002.denoised.exr')} (auto, window: frames -1, +1, "
                      "by the cameras)", out)
        self.assertNotIn("error", out)

    def test_equirectangular_and_fisheye_cameras_under_motion_blur_reproject_and_a_mirror_ball_is_said_to_not(self):
        # The equirectangular camera's range goes into the note, and the window follows it.
        turn = ("c = s.camera; c.keyframe_insert('rotation_euler', frame=1); c.rotation_euler[2] += 0.05; "
                "c.keyframe_insert('rotation_euler', frame=3); c.data.type = 'PANO'; ")
        expr = ("import bpy; s = bpy.context.scene; s.frame_end = 3; s.cycles_filter.window = 1; "
                "s.render.use_motion_blur = True; " + turn + "c.data.cycles.panorama_type = 'EQUIRECTANGULAR'")
        out = self.animation("equirect", expr)
        info = subprocess.run(["iinfo", "-v", w("equirect_0002.exr")], capture_output=True, text=True).stdout
        self.assertIn('\\"type\\":\\"EQUIRECTANGULAR\\",\\"longitude\\":[', info)
        self.assertIn(f"denoised {w('equirect_0002.exr')} -> {w('equirect_0002.denoised.exr')} (auto, window: frames "
                      "-1, +1, by the cameras)", out)
        self.assertNotIn("error", out)
        # An equisolid fisheye's lens and sensor go into the note, and the window follows them.
        expr = ("import bpy; s = bpy.context.scene; s.frame_end = 3; s.cycles_filter.window = 1; "
                "s.render.use_motion_blur = True; " + turn + "c.data.cycles.panorama_type = 'FISHEYE_EQUISOLID'")
        out = self.animation("equisolid", expr)
        info = subprocess.run(["iinfo", "-v", w("equisolid_0002.exr")], capture_output=True, text=True).stdout
        self.assertIn('\\"type\\":\\"FISHEYE_EQUISOLID\\",\\"fov\\":', info)
        self.assertIn('\\"sensor\\":[', info)
        self.assertIn(f"denoised {w('equisolid_0002.exr')} -> {w('equisolid_0002.denoised.exr')} (auto, window: "
                      "frames -1, +1, by the cameras)", out)
        self.assertNotIn("error", out)
        # A mirror ball's motion is not in its note: the add-on says so before it renders.
        expr = ("import bpy; s = bpy.context.scene; s.frame_end = 2; s.cycles_filter.window = 1; "
                "s.render.use_motion_blur = True; " + turn + "c.data.cycles.panorama_type = 'MIRRORBALL'")
        out = self.animation("mirrorball", expr)
        self.assertIn("each frame is denoised alone: turn motion blur off", out)
        self.assertNotIn("by the cameras)", out)
        self.assertNotIn("error", out)

    def test_a_still_is_denoised_alone_and_its_passes_kept(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("still_####"), "-f", "2")
        out = r.stdout + r.stderr
        self.assertEqual(r.returncode, 0, out)
        self.assertIn(f"denoised {w('still_0002.exr')} -> {w('still_0002.denoised.exr')} (auto)", out)
        self.assertNotIn("ViewLayer.Vector.X", channels(w("still_0002.exr")))

    def test_memory_is_flat_over_100_frames(self):
        # A 100-frame -a render (32x32, 1 spp): Blender's peak memory, ours in it, as the
        # add-on logs it after each frame, grows by at most 5% from frame 10 to frame 100.
        expr = ("import bpy; s = bpy.context.scene; s.frame_end = 100; s.cycles.samples = 1; "
                "s.render.resolution_x = s.render.resolution_y = 32")
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("hundred/f_####"),
                    "--python-expr", expr, "-a", timeout=900)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        peaks = [float(l.rsplit("peak memory ", 1)[1].split()[0]) for l in r.stdout.splitlines()
                 if l.startswith("cycles-filter: denoised") and "peak memory" in l]
        self.assertEqual(len(peaks), 100, r.stdout[-3000:])
        self.assertLessEqual(peaks[99], 1.05 * peaks[9], peaks)

    def test_two_halves(self):
        # The scene's frames 1-2, each rendered as two halves of its 4 samples (sample_offset
        # 0 and 2): the halves, their whole render and its denoised image are written; the
        # denoise uses the variance the halves measure.
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("halves_####"), "--python-expr",
                    "import bpy, cycles_filter; cycles_filter.render_halves(); r = bpy.context.scene.render; "
                    "print('note after:', repr(r.stamp_note_text), r.use_stamp_note)")
        out = r.stdout + r.stderr
        self.assertEqual(r.returncode, 0, out)
        for f in (1, 2):
            for name in (f"halves_000{f}_A.exr", f"halves_000{f}_B.exr", f"halves_000{f}.exr",
                         f"halves_000{f}.denoised.exr"):
                self.assertTrue(os.path.exists(w(name)), name + "\n" + out)
            self.assertIn(f"rendered frame {f} as two halves of 2 samples", out)
        self.assertIn("variance: halves", out)
        self.assertNotIn("error", out.replace("sample_offset", ""))
        hdr = lambda p: subprocess.run(["iinfo", "-v", p], capture_output=True, text=True).stdout
        self.assertIn('cycles.ViewLayer.samples: "2"', hdr(w("halves_0001_A.exr")))
        # Each half's note says which samples it holds; the scene's own note comes back after.
        for half, offset in (("A", 0), ("B", 2)):
            self.assertIn(f'\\"offset\\":{offset},\\"count\\":2', hdr(w(f"halves_0001_{half}.exr")))
        self.assertIn("note after: '' False", out)
        self.assertIn('cycles.ViewLayer.samples: "4"', hdr(w("halves_0001.exr")))
        self.assertIn("ViewLayer.Noisy Image.R", channels(w("halves_0001.denoised.exr")))
        self.assertLess(relmse(w("halves_0001.denoised.exr"), w("ref_0001.exr")),
                        relmse(w("halves_0001.exr"), w("ref_0001.exr")))
        # Not one denoise per half: only the pair is denoised.
        self.assertNotIn("denoised " + w("halves_0001_A.exr"), out)

    def test_two_halves_need_an_even_sample_count(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("odd_####"), "--python-expr",
                    "import bpy, cycles_filter; bpy.context.scene.cycles.samples = 3; "
                    "cycles_filter.render_halves(animation=False)")
        self.assertIn("cycles-filter: error: two halves need an even sample count of 2 or more, not 3", r.stdout)
        self.assertFalse([f for f in os.listdir(WORK) if f.startswith("odd_")])

    def test_only_the_passes_the_scene_needs(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("passes_####"), "-f", "1")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        ch = channels(w("passes_0001.exr"))
        for needed in ("DiffDir", "DiffInd", "DiffCol", "GlossDir", "Denoising Albedo"):
            self.assertIn(f"ViewLayer.{needed}.R", ch)
        for unneeded in ("TransDir", "TransInd", "TransCol", "VolumeDir", "VolumeInd"):
            self.assertNotIn(f"ViewLayer.{unneeded}.R", ch)  # no glass, no volume here

    def test_settings_from_python_expr_and_png(self):
        expr = ("import bpy; s = bpy.context.scene.cycles_filter; s.filter = 'separable'; "
                "s.suffix = '_clean'; s.write_png = True")
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "--python-expr", expr, "-o",
                    w("cfg_####"), "-f", "1")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("(separable):", r.stdout)
        self.assertTrue(os.path.exists(w("cfg_0001_clean.exr")))
        self.assertGreater(os.path.getsize(w("cfg_0001_clean.png")), 0)

    def test_broken_library_path_keeps_the_render(self):
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "-o", w("broken_####"), "-f", "1",
                    env={"LIBFILTER_PATH": "/nonexistent/libfilter.so"})
        out = r.stdout + r.stderr
        self.assertEqual(r.returncode, 0, out)
        self.assertIn("cycles-filter: error:", out)
        self.assertIn("/nonexistent/libfilter.so", out)
        self.assertTrue(os.path.exists(w("broken_0001.exr")))
        self.assertFalse(os.path.exists(w("broken_0001.denoised.exr")))
        self.assertGreater(len(channels(w("broken_0001.exr"))), 10)

    def test_operator_on_an_existing_exr(self):
        # A render made with the add-on disabled, then denoised by the operator.
        src = w("op_src.exr")
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "--python-expr",
                    "import bpy; s = bpy.context.scene; s.cycles_filter.enabled = False; "
                    "s.cycles.use_denoising = False; s.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'; "
                    "s.view_layers[0].cycles.denoising_store_passes = True",
                    "-o", w("op_####"), "-f", "1")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertFalse(os.path.exists(w("op_0001.denoised.exr")))  # disabled: nothing written
        os.rename(w("op_0001.exr"), src)
        before = os.path.getmtime(src)
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "--python-expr",
                    f"import bpy; print('RESULT', bpy.ops.cycles_filter.denoise(filepath={src!r}))")
        self.assertIn("RESULT {'FINISHED'}", r.stdout, r.stdout + r.stderr)
        self.assertTrue(os.path.exists(w("op_src.denoised.exr")))
        self.assertEqual(os.path.getmtime(src), before)
        # A missing file: the operator reports the error (bpy.ops raises it in background mode).
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "--python-expr",
                    "import bpy\ntry:\n    bpy.ops.cycles_filter.denoise(filepath='/no/such.exr')\n"
                    "except RuntimeError as e:\n    print('REPORTED', e)")
        self.assertIn("REPORTED Error: cycles-filter: /no/such.exr: no such file", r.stdout, r.stdout + r.stderr)


    def test_from_the_ui(self):
        # Blender with its window (on Xvfb), the add-on enabled, a still rendered as the Render
        # menu does it: written to the output path itself, denoised once, beside it.
        ui = (
            "import bpy, os\n"
            "def step():\n"
            "    s = bpy.context.scene\n"
            "    s.render.engine = 'CYCLES'; s.cycles.samples = 4\n"
            "    s.render.resolution_x = s.render.resolution_y = 64\n"
            "    s.render.resolution_percentage = 100\n"
            f"    s.render.filepath = {w('ui_still.exr')!r}\n"
            "    print('PANEL', hasattr(bpy.types, 'RENDER_PT_cycles_filter'))\n"
            "    bpy.ops.render.render(write_still=True)\n"
            "    bpy.ops.wm.quit_blender()\n"
            "bpy.app.timers.register(step, first_interval=1.0)\n")
        with open(w("ui.py"), "w") as f:
            f.write(ui)
        r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", "blender", "--factory-startup",
                            "--addons", "cycles_filter", "--python", w("ui.py")], capture_output=True, text=True,
                           timeout=300, env=dict(os.environ, BLENDER_USER_SCRIPTS=SCRIPTS))
        self.assertIn("PANEL True", r.stdout, r.stdout + r.stderr)
        self.assertTrue(os.path.exists(w("ui_still.exr")), r.stdout + r.stderr)
        self.assertTrue(os.path.exists(w("ui_still.denoised.exr")), r.stdout + r.stderr)
        self.assertEqual(r.stdout.count("cycles-filter: denoised"), 1, r.stdout)

    def test_bad_files_give_a_clear_error_and_no_output(self):
        bad = {"empty.exr": b"", "text.exr": b"not an exr\n"}
        with open(w("ref_0001.exr"), "rb") as f:  # a real render, cut short
            data = f.read()
            bad["truncated.exr"] = data[: len(data) // 2]
        expr = "import bpy\n"
        for name, data in bad.items():
            with open(w(name), "wb") as f:
                f.write(data)
            expr += (f"try:\n    bpy.ops.cycles_filter.denoise(filepath={w(name)!r})\n"
                     f"except RuntimeError as e:\n    print('REPORTED', e)\n")
        r = blender(w("scene.blend"), "--addons", "cycles_filter", "--python-expr", expr)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        reported = [l for l in r.stdout.splitlines() if l.startswith("REPORTED")]
        self.assertEqual(len(reported), 3, r.stdout)
        for line, what in zip(reported, ("empty", "not an OpenEXR", "truncated")):
            self.assertIn(what, line)
        for name in bad:
            self.assertFalse(os.path.exists(w(name[:-4] + ".denoised.exr")))


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
