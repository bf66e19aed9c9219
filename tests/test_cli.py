#!/usr/bin/env python3
"""cycles-filter end to end on real Blender renders.

usage: test_cli.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import unittest

from cli_case import OUT, fx, out, read_bytes, run


def exr_channels(path):
    r = subprocess.run(["iinfo", "-v", path], capture_output=True, text=True, check=True)
    line = next(l for l in r.stdout.splitlines() if "channel list:" in l)
    return [c.strip().split(" (")[0] for c in line.split("channel list:")[1].split(",")]


class Cli(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(OUT, ignore_errors=True)
        os.makedirs(OUT)

    def test_denoise_lowers_error_against_reference(self):
        for spp in (4, 16):
            r = run(fx(f"box_{spp}spp.exr"), "-o", out(f"box_{spp}.exr"), "--reference",
                    fx("box_reference.exr"), "--json", "--png", out(f"box_{spp}.png"),
                    "--png-noisy", out(f"box_{spp}_noisy.png"), "--view", "Filmic")
            self.assertEqual(r.returncode, 0, r.stderr)
            rep = json.loads(r.stdout)
            for key in ("filter", "params", "width", "height", "passes_used", "timings_ms", "input",
                        "output"):
                self.assertIn(key, rep)
            for key in ("load", "filter", "write"):
                self.assertGreaterEqual(rep["timings_ms"][key], 0)
            for key in ("relmse", "relmse_trim", "psnr", "ssim"):
                self.assertIn(key, rep["output"])
            self.assertLess(rep["output"]["relmse"], rep["input"]["relmse"] / 2, rep)
            self.assertGreater(rep["output"]["ssim"], rep["input"]["ssim"])
            self.assertIn("DiffInd", rep["passes_used"])
            self.assertEqual(rep["layers"][0]["path"], "light_passes")
            self.assertTrue(os.path.getsize(out(f"box_{spp}.png")) > 0)
            self.assertTrue(os.path.getsize(out(f"box_{spp}_noisy.png")) > 0)

    def test_a_volume_is_sized_to_its_noise_at_two_samples(self):
        # Half A of the fog is a 2-spp render. The pixels flat in the fog's guides (the
        # surfaces behind it) hold none of its light; its noise is measured on the lit ones.
        r = run(fx("fog_4spp_A.exr"), "-o", out("fog_2spp.exr"), "--json", "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        volume = next(t for t in json.loads(r.stdout)["layers"][0]["terms"] if t["pass"] == "VolumeDir")
        self.assertTrue(volume["filtered"], volume)
        self.assertGreater(volume["noise"], 0.1, volume)
        self.assertIn("atrous with", volume["note"], volume)

    def test_output_keeps_every_channel(self):
        r = run(fx("box_4spp.exr"), "-o", out("keep.exr"), "--passes", "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        cin, cout = exr_channels(fx("box_4spp.exr")), exr_channels(out("keep.exr"))
        self.assertTrue(set(cin) <= set(cout), set(cin) - set(cout))
        self.assertIn("ViewLayer.Noisy Image.R", cout)
        self.assertIn("ViewLayer.Denoised DiffInd.R", cout)
        self.assertNotIn("ViewLayer.Denoised TransDir.R", cout)  # no glass: empty, skipped
        hdr = subprocess.run(["iinfo", "-v", out("keep.exr")], capture_output=True, text=True).stdout
        self.assertIn('cycles.ViewLayer.samples: "4"', hdr)

    def test_albedo_path_on_half_render(self):
        r = run(fx("box_half_albedo.exr"), "-o", out("half.exr"), "--json", "--reference",
                fx("box_reference.exr"))
        self.assertEqual(r.returncode, 0, r.stderr)
        rep = json.loads(r.stdout)
        self.assertEqual(rep["layers"][0]["path"], "albedo_demodulation")
        self.assertNotIn("DiffInd", rep["passes_used"])  # loads only what the path uses
        self.assertLess(rep["output"]["relmse"], rep["input"]["relmse"])

    def test_openimageio_loaded_only_where_a_file_needs_it(self):
        # The loader's own record of what it opened (LD_DEBUG=files, on stderr).
        def opened(*args):
            r = subprocess.run([sys.argv[1], *args], capture_output=True, text=True, timeout=600,
                               env=dict(os.environ, LD_DEBUG="files"))
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            return "libOpenImageIO.so" in r.stderr, "libfilter_oiio.so" in r.stderr
        self.assertEqual(opened(fx("box_4spp.exr"), "-o", out("no_oiio.exr"), "-q"), (False, False))
        # A tiled copy of the render, and a PNG preview, go through the module.
        tiled = out("box_4spp_tiled.exr")
        subprocess.run(["oiiotool", fx("box_4spp.exr"), "--tile", "32", "32", "-o", tiled], check=True)
        self.assertEqual(opened(tiled, "-o", out("tiled_out.exr"), "-q"), (True, True))
        self.assertEqual(exr_channels(out("tiled_out.exr")), exr_channels(out("no_oiio.exr")))
        self.assertEqual(opened(fx("box_4spp.exr"), "-o", out("png_out.exr"), "--png", out("png_out.png"), "-q"),
                         (True, True))
        self.assertGreater(os.path.getsize(out("png_out.png")), 0)

    def test_layers_and_views(self):
        r = run(fx("two_layers.exr"), "-o", out("two.exr"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(sorted(l["name"] for l in json.loads(r.stdout)["layers"]),
                         ["Back Layer", "ViewLayer"])
        r = run(fx("two_layers.exr"), "-o", out("one.exr"), "--json", "--layer", "Back Layer")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual([l["name"] for l in json.loads(r.stdout)["layers"]], ["Back Layer"])
        self.assertIn("Back Layer.Noisy Image.R", exr_channels(out("one.exr")))
        self.assertNotIn("ViewLayer.Noisy Image.R", exr_channels(out("one.exr")))
        r = run(fx("two_layers.exr"), "-o", out("none.exr"), "--layer", "Nope")
        self.assertEqual(r.returncode, 1)
        self.assertIn("no layer 'Nope'", r.stderr)
        self.assertFalse(os.path.exists(out("none.exr")))
        r = run(fx("stereo.exr"), "-o", out("stereo.exr"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("ViewLayer.Combined.left.R", exr_channels(out("stereo.exr")))
        self.assertIn("ViewLayer.Noisy Image.right.R", exr_channels(out("stereo.exr")))

    def test_frame_sequence_into_folder(self):
        r = run(fx("box_4spp.exr"), fx("box_16spp.exr"), "-o", out("seq"), "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(out("seq/box_4spp.denoised.exr")))
        self.assertTrue(os.path.exists(out("seq/box_16spp.denoised.exr")))

    def test_frame_patterns_shards_and_resume(self):
        frames = out("pattern")
        os.makedirs(frames)
        for f in (1, 2, 3, 5):
            os.link(fx("box_4spp.exr"), os.path.join(frames, f"r_{f:04d}.exr"))
        pattern, target = os.path.join(frames, "r_####.exr"), out("pattern_out/d_####.exr")
        # A frame of the range missing: an error naming it, and nothing written.
        r = run(pattern, "--frames", "1-5", "-o", target, "-q")
        self.assertEqual(r.returncode, 1)
        self.assertIn("r_0004.exr: missing frame", r.stderr)
        self.assertFalse(os.path.exists(out("pattern_out")))
        # Two shards of the frames on disk: each frame in exactly one.
        done = []
        for shard in ("1/2", "2/2"):
            r = run(pattern, "-o", target, "-q", "--shard", shard, "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            done.append(sorted(os.listdir(out("pattern_out"))))
        self.assertEqual(len(done[0]), 2)
        self.assertEqual(done[1], ["d_0001.exr", "d_0002.exr", "d_0003.exr", "d_0005.exr"])
        # Resume: only the frame whose output is gone is made again.
        os.remove(out("pattern_out/d_0002.exr"))
        before = {f: os.stat(out("pattern_out/" + f)).st_mtime_ns for f in ("d_0001.exr", "d_0003.exr")}
        r = run(pattern, "--frames", "1-5", "--skip-missing", "-o", target, "-q", "--resume")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("r_0004.exr: missing, skipped", r.stderr)
        self.assertEqual(r.stdout.count("up to date"), 3, r.stdout)
        self.assertIn("r_0002.exr ->", r.stdout)
        for f, t in before.items():
            self.assertEqual(os.stat(out("pattern_out/" + f)).st_mtime_ns, t)
        # Other settings are not up to date.
        r = run(pattern, "-o", target, "-q", "--resume", "--filter", "separable")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("up to date", r.stdout)
        # A frame unlike the first is refused by name; the others are denoised.
        os.link(fx("glass_4spp.exr"), os.path.join(frames, "r_0006.exr"))
        r = run(pattern, "--frames", "5-6", "-o", out("mixed/"), "-q")
        self.assertEqual(r.returncode, 1)
        self.assertIn("r_0006.exr: does not match the sequence's first frame", r.stderr)
        self.assertTrue(os.path.exists(out("mixed/r_0005.denoised.exr")))
        self.assertFalse(os.path.exists(out("mixed/r_0006.denoised.exr")))
        for bad in (("--frames", "5-1"), ("--shard", "3/2"), ("--frames", "x")):
            r = run(pattern, "-o", out("bad/"), *bad)
            self.assertEqual(r.returncode, 2, bad)
        r = run(fx("box_4spp.exr"), "--frames", "1-3", "-o", out("bad.exr"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("'#' frame pattern", r.stderr)

    def test_bad_inputs_exit_1_name_the_file_and_write_nothing(self):
        open(out("empty.exr"), "w").close()
        with open(out("text.exr"), "w") as f:
            f.write("not an exr\n")
        with open(fx("box_4spp.exr"), "rb") as f:
            data = f.read()
        with open(out("trunc.exr"), "wb") as f:
            f.write(data[: len(data) // 2])
        # No Combined; parts of different sizes; a header claiming 100000 x 100000 pixels.
        subprocess.run(["oiiotool", fx("box_4spp.exr"), "--ch",
                        "ViewLayer.DiffCol.R,ViewLayer.DiffCol.G,ViewLayer.DiffCol.B", "-o",
                        out("nocombined.exr")], check=True)
        subprocess.run(["oiiotool", "--create", "64x64", "3", "--chnames",
                        "ViewLayer.Combined.R,ViewLayer.Combined.G,ViewLayer.Combined.B",
                        "--create", "32x32", "3", "--chnames",
                        "ViewLayer.DiffCol.R,ViewLayer.DiffCol.G,ViewLayer.DiffCol.B",
                        "--fullsize", "64x64+0+0", "--siappend", "-o", out("parts.exr")], check=True)
        key = b"dataWindow\x00box2i\x00"
        data = read_bytes(fx("stereo.exr"))
        i = data.index(key) + len(key) + 4
        with open(out("huge.exr"), "wb") as f:
            f.write(data[:i] + struct.pack("<4i", 0, 0, 99999, 99999) + data[i + 16:])
        cases = {"empty.exr": "empty", "text.exr": "not an OpenEXR", "trunc.exr": "truncated",
                 "nocombined.exr": "no Combined pass", "parts.exr": "passes of different sizes",
                 "huge.exr": "over the limit", "missing.exr": "No such file"}
        for name, what in cases.items():
            target = out("bad_" + name)
            r = run(out(name), "-o", target)
            self.assertEqual(r.returncode, 1, (name, r.stderr))
            self.assertIn(name, r.stderr)
            self.assertIn(what, r.stderr)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertFalse(os.path.exists(target))
            self.assertEqual([f for f in os.listdir(OUT) if ".partial-" in f], [])
        r = run(fx("box_4spp.exr"), "-o", "/etc/passwd/x.exr")  # a folder that cannot be
        self.assertEqual(r.returncode, 1)
        self.assertIn("/etc/passwd/x.exr: cannot write", r.stderr)
        r = run(fx("box_4spp.exr"), "-o", out("x.exr"), "--reference", fx("stereo.exr"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("reference is 64x64 but the render is 96x96", r.stderr)
        r = run(fx("box_4spp.exr"), "-o", out("y.exr"), "--max-pixels", "1000")
        self.assertEqual(r.returncode, 1)
        self.assertIn("over the limit", r.stderr)

    def test_refuses_to_overwrite_input(self):
        src = out("input_copy.exr")
        shutil.copy(fx("box_4spp.exr"), src)
        before = read_bytes(src)
        r = run(src, "-o", src)
        self.assertEqual(r.returncode, 1)
        self.assertIn("refusing to overwrite", r.stderr)
        self.assertEqual(read_bytes(src), before)

    def test_usage_errors_exit_2_and_help_teaches(self):
        self.assertEqual(run().returncode, 2)
        r = run(fx("box_4spp.exr"), "-o", out("z.exr"), "--filter", "bilateral", "--radius", "x")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--radius: 'x' is not a valid value", r.stderr)
        r = run(fx("box_4spp.exr"), "-o", out("z.exr"), "--filter", "atrous", "--radius", "3")
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown parameter 'radius' for filter 'atrous'", r.stderr)
        self.assertFalse(os.path.exists(out("z.exr")))
        h = run("--help")
        self.assertEqual(h.returncode, 0)
        for word in ("--reference", "--radius", "Denoising Data", "Noisy Image", "Exit status"):
            self.assertIn(word, h.stdout)
        r = run(fx("box_4spp.exr"), "-o", out("w.exr"), "--filter", "nosuch")
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown filter type 'nosuch'", r.stderr)

    def test_blender_loads_the_output_back(self):
        r = run(fx("box_4spp.exr"), "-o", out("for_blender.exr"), "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        script = (
            "import bpy, sys\n"
            f"img = bpy.data.images.load({out('for_blender.exr')!r})\n"
            "bpy.context.scene.use_nodes = True\n"
            "node = bpy.context.scene.node_tree.nodes.new('CompositorNodeImage')\n"
            "node.image = img\n"
            "print('TYPE', img.type)\n"
            "print('SOCKETS', '|'.join(o.name for o in node.outputs if o.enabled))\n")
        b = subprocess.run(["blender", "-b", "--factory-startup", "--python-expr", script],
                           capture_output=True, text=True, timeout=300)
        self.assertIn("TYPE MULTILAYER", b.stdout, b.stdout + b.stderr)
        sockets = next(l for l in b.stdout.splitlines() if l.startswith("SOCKETS")).split(" ", 1)[1]
        for name in ("Combined", "Noisy Image", "DiffInd", "Denoising Albedo"):
            self.assertIn(name, sockets.split("|"))


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
