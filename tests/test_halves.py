#!/usr/bin/env python3
"""cycles-filter --halves on real Blender half renders (Cycles' sample_offset 0 and N/2).

usage: test_halves.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR
"""
import json
import os
import re
import shutil
import subprocess
import sys
import unittest

from cli_case import OUT, fx, out, read_bytes, run


def channel(path, name, to):
    """One channel of an EXR, as a one-channel EXR at `to`."""
    subprocess.run(["oiiotool", path, "--ch", name, "-o", to], check=True, capture_output=True)
    return to


def same_values(a, b, tolerance):
    """idiff: every value of a within `tolerance` of b's."""
    r = subprocess.run(["idiff", "-a", "-fail", str(tolerance), "-warn", str(tolerance), a, b],
                       capture_output=True, text=True)
    return r.returncode == 0, r.stdout


class Halves(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(OUT, ignore_errors=True)
        os.makedirs(OUT)

    def halves(self, *args):
        return run("--halves", fx("fog_4spp_A.exr"), fx("fog_4spp_B.exr"), *args)

    def test_output_is_the_whole_render_denoised(self):
        r = self.halves("-o", out("fog.exr"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        rep = json.loads(r.stdout)
        self.assertEqual(rep["half_b_file"], fx("fog_4spp_B.exr"))
        self.assertEqual(rep["layers"][0]["variance"], "halves")
        self.assertEqual(rep["render"]["samples"], "4")  # the whole render's: 2 + 2
        hdr = subprocess.run(["iinfo", "-v", out("fog.exr")], capture_output=True, text=True).stdout
        self.assertIn('cycles.ViewLayer.samples: "4"', hdr)
        # Its note holds the halves' samples together (render.py writes the add-on's note).
        self.assertIn('\\"samples\\":{\\"animated_seed\\":false,\\"count\\":4,\\"offset\\":0,\\"seed\\":0}', hdr)
        # The passes the output carries over are the 4-spp render's: the mean of the halves,
        # the light passes weighted by their colours, the depth of the first sample.
        full = fx("fog_4spp.exr")
        for ours, theirs in (("Noisy Image.R", "Combined.R"), ("DiffDir.G", "DiffDir.G"),
                             ("GlossInd.B", "GlossInd.B"), ("Depth.Z", "Depth.Z"),
                             ("Denoising Albedo.R", "Denoising Albedo.R"), ("Normal.X", "Normal.X")):
            a = channel(out("fog.exr"), "ViewLayer." + ours, out("ours.exr"))
            b = channel(full, "ViewLayer." + theirs, out("theirs.exr"))
            ok, why = same_values(a, b, 1e-5)
            self.assertTrue(ok, (ours, why))
        # ...and the denoised Combined is not the noisy one.
        a = channel(out("fog.exr"), "ViewLayer.Combined.R", out("ours.exr"))
        b = channel(full, "ViewLayer.Combined.R", out("theirs.exr"))
        self.assertFalse(same_values(a, b, 1e-3)[0])

    def test_the_text_report_names_both_halves(self):
        r = self.halves("-o", out("text.exr"))
        self.assertEqual(r.returncode, 0, r.stderr)
        first = r.stdout.splitlines()[0]
        self.assertTrue(first.startswith(fx("fog_4spp_A.exr") + " + " + fx("fog_4spp_B.exr") + " -> "), first)
        self.assertIn("rendered at 4 spp", first)
        self.assertIn("variance from the halves", r.stdout)

    def test_halves_denoise_against_the_reference(self):
        r = run("--halves", fx("box_16spp_A.exr"), fx("box_16spp_B.exr"), "-o", out("box.exr"), "--json",
                "--reference", fx("box_reference.exr"))
        self.assertEqual(r.returncode, 0, r.stderr)
        rep = json.loads(r.stdout)
        single = json.loads(run(fx("box_16spp.exr"), "-o", out("box_single.exr"), "--json", "--reference",
                                fx("box_reference.exr")).stdout)
        # The same samples: the noisy input scores the same either way.
        self.assertAlmostEqual(rep["input"]["relmse"], single["input"]["relmse"], delta=1e-3 * single["input"]["relmse"])
        self.assertLess(rep["output"]["relmse"], rep["input"]["relmse"] / 2, rep)
        self.assertLess(abs(rep["output"]["bias"]), 0.015, rep)

    def test_regression_chooses_its_window_per_pixel_from_the_halves(self):
        def regression(*inputs):
            r = run(*inputs, "-o", out("reg.exr"), "--json", "--filter", "regression",
                    "--reference", fx("box_reference.exr"))
            self.assertEqual(r.returncode, 0, r.stderr)
            rep = json.loads(r.stdout)
            notes = {t["pass"]: t["note"] for t in rep["layers"][0]["terms"] if t.get("filtered")}
            return rep, notes
        halves, notes = regression("--halves", fx("box_16spp_A.exr"), fx("box_16spp_B.exr"))
        self.assertIn("DiffInd", notes)
        shares = re.findall(r"(\d+) at (\d+)%", notes["DiffInd"])
        self.assertEqual(len(shares), 2, notes)  # a window and one half as wide
        self.assertEqual(int(shares[1][0]), int(shares[0][0]) // 2)
        self.assertAlmostEqual(sum(int(p) for _, p in shares), 100, delta=1)
        self.assertLess(halves["output"]["relmse"], halves["input"]["relmse"] / 2, halves)
        self.assertLess(abs(halves["output"]["bias"]), 0.015, halves)
        # --passes writes the window chosen at each pixel: the two radii, 0 where not filtered.
        r = run("--halves", fx("box_16spp_A.exr"), fx("box_16spp_B.exr"), "-o", out("reg_map.exr"), "-q",
                "--filter", "regression", "--passes")
        self.assertEqual(r.returncode, 0, r.stderr)
        radius = channel(out("reg_map.exr"), "ViewLayer.Denoised DiffInd Radius.X", out("radius.exr"))
        stats = subprocess.run(["oiiotool", radius, "--printstats"], capture_output=True, text=True).stdout
        wide, narrow = int(shares[0][0]), int(shares[1][0])
        self.assertIn(f"Stats Max: {wide:.6f}", stats)
        self.assertIn("Stats Min: 0.000000", stats)  # the box's black border: no light to fit
        self.assertNotIn(f"Stats Max: {narrow:.6f}", stats)
        one, notes = regression(fx("box_16spp.exr"))  # one render: one window
        self.assertEqual(len(re.findall(r"(\d+) at (\d+)%", notes["DiffInd"])), 1, notes)
        self.assertLess(one["output"]["relmse"], one["input"]["relmse"] / 2, one)

    def test_bilateral_family_takes_each_pixels_variance_from_the_halves(self):
        r = self.halves("-o", out("bil.exr"), "--filter", "bilateral", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        halves = json.loads(r.stdout)["layers"][0]
        self.assertEqual(halves["variance"], "halves")
        r = run(fx("fog_4spp.exr"), "-o", out("bil_one.exr"), "--filter", "bilateral", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        one = json.loads(r.stdout)["layers"][0]
        self.assertNotIn("variance", one)
        # The same samples; the noise figure of the volume's light measured two ways.
        noise = lambda layer: next(t["noise"] for t in layer["terms"] if t["pass"] == "VolumeDir")
        self.assertGreater(noise(halves), 0)
        self.assertNotAlmostEqual(noise(halves), noise(one), delta=0.01 * noise(one))
        # Each pixel's colour bandwidth from its variance: on the box, against its reference,
        # no worse than one render of the same samples, and no blotches.
        for flt in ("bilateral", "separable", "manifold"):
            rep = {}
            for mode, inputs in (("one", [fx("box_16spp.exr")]),
                                 ("halves", ["--halves", fx("box_16spp_A.exr"), fx("box_16spp_B.exr")])):
                r = run(*inputs, "-o", out(f"box_{flt}_{mode}.exr"), "-q", "--json", "--filter", flt,
                        "--reference", fx("box_reference.exr"))
                self.assertEqual(r.returncode, 0, r.stderr)
                rep[mode] = json.loads(r.stdout)
            h, o = rep["halves"], rep["one"]
            self.assertLess(h["output"]["relmse"], o["output"]["relmse"], (flt, h["output"], o["output"]))
            self.assertLess(h["output"]["relmse"], h["input"]["relmse"] / 2, flt)
            self.assertLess(h["output"]["relmse_lowfreq"], h["input"]["relmse_lowfreq"], flt)
            self.assertLess(abs(h["output"]["bias"]), 0.005, flt)

    def test_a_volume_keeps_the_renders_own_noise_in_the_atrous_family(self):
        def terms(*inputs, flt="auto"):
            r = run(*inputs, "-o", out(f"vol_{flt}.exr"), "--json", "--filter", flt)
            self.assertEqual(r.returncode, 0, r.stderr)
            return {t["pass"]: t for t in json.loads(r.stdout)["layers"][0]["terms"]}
        for flt in ("auto", "atrous", "regression"):
            halves = terms("--halves", fx("fog_4spp_A.exr"), fx("fog_4spp_B.exr"), flt=flt)
            one = terms(fx("fog_4spp.exr"), flt=flt)
            # The volume's figure is the render's own (the halves' mean is that render)...
            self.assertAlmostEqual(halves["VolumeDir"]["noise"], one["VolumeDir"]["noise"],
                                   delta=1e-4 * one["VolumeDir"]["noise"])
            self.assertIn("not the halves", halves["VolumeDir"]["note"])
            # ...a surface's is the halves'.
            self.assertNotAlmostEqual(halves["DiffInd"]["noise"], one["DiffInd"]["noise"],
                                      delta=0.01 * one["DiffInd"]["noise"])
            self.assertNotIn("not the halves", halves["DiffInd"].get("note", ""))

    def test_refused_halves(self):
        a, b = fx("fog_4spp_A.exr"), fx("fog_4spp_B.exr")
        twin, plain_twin = out("fog_4spp_A_copy.exr"), out("box_4spp_copy.exr")
        shutil.copyfile(a, twin)
        shutil.copyfile(fx("box_4spp.exr"), plain_twin)  # no note: told apart by their pixels
        cases = [
            ((a, a), "the same file given as both halves"),
            ((a, fx("box_16spp_B.exr")), "halves of different sizes"),
            ((a, fx("fog_4spp.exr")), "halves of different sample counts"),
            ((a, fx("two_layers.exr")), "halves with different channels"),
            ((fx("box_4spp.exr"), plain_twin), "the halves hold the same samples"),
            # Their headers' notes say which samples each holds.
            ((a, twin), "halves rendered from the same sample offset (0)"),
            ((a, fx("fog_4spp_seed1_B.exr")), "halves of different seeds (0 and 1)"),
            ((a, fx("fog_4spp_late_B.exr")), "halves that are not one run of samples (2 from sample 0, 2 from sample 4)"),
        ]
        for (x, y), why in cases:
            before = read_bytes(y)
            r = run("--halves", x, y, "-o", out("refused.exr"))
            self.assertEqual(r.returncode, 1, (why, r.stderr))
            self.assertIn(why, r.stderr)
            self.assertFalse(os.path.exists(out("refused.exr")), why)
            self.assertEqual(read_bytes(y), before)

    def test_halves_checked_against_their_whole_render(self):
        a, b = fx("box_16spp_A.exr"), fx("box_16spp_B.exr")
        r = run("--halves", a, b, "--full", fx("box_16spp.exr"), "-o", out("full_ok.exr"), "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(out("full_ok.exr")))
        # Another render of the frame (4 spp, its own samples), a half, another size: refused.
        for full, why in ((fx("box_4spp.exr"), "its Combined differs from their mean"),
                          (a, "its Combined differs from their mean"),
                          (fx("fog_4spp.exr"), "64x64, the halves are 96x96")):
            r = run("--halves", a, b, "--full", full, "-o", out("full_refused.exr"), "-q")
            self.assertEqual(r.returncode, 1, (full, r.stderr))
            self.assertIn(full + ": not the whole render of " + a + " and " + b, r.stderr)
            self.assertIn(why, r.stderr)
            self.assertFalse(os.path.exists(out("full_refused.exr")), full)
        r = run(fx("box_16spp.exr"), "--full", fx("box_16spp.exr"), "-o", out("full_usage.exr"))
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--full needs --halves", r.stderr)

    def test_a_sequence_of_halves(self):
        # Two '#' patterns: frame N of the first beside frame N of the second.
        seq = out("seq")
        os.makedirs(seq, exist_ok=True)
        for f in (1, 2):
            for half in ("A", "B"):
                link = os.path.join(seq, f"{half}_{f:04d}.exr")
                if not os.path.exists(link):
                    os.symlink(fx(f"fog_4spp_{half}.exr"), link)
        r = run("--halves", os.path.join(seq, "A_####.exr"), os.path.join(seq, "B_####.exr"),
                "-o", os.path.join(seq, "out_####.exr"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        for f in (1, 2):
            self.assertTrue(os.path.exists(os.path.join(seq, f"out_{f:04d}.exr")), f)
        self.assertIn(os.path.join(seq, "B_0002.exr"), r.stdout)

    def test_usage(self):
        for args in ([fx("fog_4spp_A.exr")], [fx("fog_4spp_A.exr"), fx("fog_4spp_B.exr"), fx("fog_4spp.exr")]):
            r = run("--halves", *args, "-o", out("usage.exr"))
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("--halves takes two INPUTs", r.stderr)

    def test_never_writes_over_a_half(self):
        b = out("b.exr")
        shutil.copyfile(fx("fog_4spp_B.exr"), b)
        before = read_bytes(b)
        r = run("--halves", fx("fog_4spp_A.exr"), b, "-o", b)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("is the input render", r.stderr)
        self.assertEqual(read_bytes(b), before)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
