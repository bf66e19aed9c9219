#!/usr/bin/env python3
"""cycles-filter bench --quick on real renders: every file is made and well formed, and an
interrupted run resumes.

usage: test_bench.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET

EXE, FIX, WORK = (os.path.abspath(a) for a in sys.argv[1:4])
DIR, OUT = os.path.join(WORK, "scenes"), os.path.join(WORK, "out")


def bench(*extra):
    return subprocess.run([EXE, "bench", DIR, "--out", OUT, "--quick", *extra], capture_output=True,
                          text=True, timeout=600)


class Bench(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(os.path.join(DIR, "box"))
        for src, dst in (("box_4spp.exr", "box_4spp.exr"), ("box_16spp.exr", "box_16spp.exr"),
                         ("box_16spp_A.exr", "box_16spp_A.exr"), ("box_16spp_B.exr", "box_16spp_B.exr"),
                         ("box_reference.exr", "reference.exr")):
            os.symlink(os.path.join(FIX, src), os.path.join(DIR, "box", dst))
        cls.first = bench()

    def test_halves_beside_the_render_of_their_budget(self):
        r = self.first
        self.assertEqual(r.returncode, 0, r.stderr)
        b = json.load(open(os.path.join(OUT, "bench.json")))
        halves = {m["filter"]: m for m in b["measurements"] if m["setting"].endswith(", halves")}
        self.assertEqual(set(halves), {"auto", "separable", "atrous", "manifold", "bilateral", "regression"})
        self.assertEqual({m["spp"] for m in halves.values()}, {16})  # box_4spp has no halves
        md = open(os.path.join(OUT, "bench.md")).read()
        self.assertIn("## Two halves against one render of the same samples", md)
        table = md.split("## Two halves against one render")[1]
        for f in halves:
            self.assertIn(f"| box | 16 | {f} | ", table)
        self.assertIn("Geometric mean of relMSE halves / one: ", table)

    def test_every_file_is_written_and_well_formed(self):
        r = self.first
        self.assertEqual(r.returncode, 0, r.stderr)
        b = json.load(open(os.path.join(OUT, "bench.json")))
        for key in ("machine", "library_version", "measurements", "flags"):
            self.assertIn(key, b)
        self.assertIn("cpu", b["machine"])
        filters = {m["filter"] for m in b["measurements"]}
        self.assertEqual(filters, {"raw", "auto", "separable", "atrous", "manifold", "bilateral", "regression"})
        for m in b["measurements"]:
            self.assertEqual(m["scene"], "box")
            self.assertIn(m["spp"], (4, 16))
            self.assertGreater(m["render_s"], 0)
            if m["filter"] != "raw":
                self.assertEqual(len(m["filter_ms_runs"]), 3)
                self.assertEqual(m["filter_ms"], sorted(m["filter_ms_runs"])[1])  # the median
                self.assertLess(m["metrics"]["relmse"], [r for r in b["measurements"] if r["filter"] == "raw"
                                                         and r["spp"] == m["spp"]][0]["metrics"]["relmse"])
                # the light kept: the mean within 1% of the input's, so no bias flag
                self.assertLess(abs(m["metrics"]["bias"]), 0.01, m)
                self.assertGreater(m["metrics"]["relmse_lowfreq"], 0)
            else:
                self.assertEqual(m["metrics"]["bias"], 0.0)  # the input against itself
        for svg in ("pareto_box.svg", "crops_box.svg", "windows_box.svg"):
            root = ET.parse(os.path.join(OUT, svg)).getroot()
            self.assertTrue(root.tag.endswith("svg"))
        # regression's window per pixel on the box's halves: a grey map per light pass it chose for
        windows = ET.parse(os.path.join(OUT, "windows_box.svg")).getroot()
        labels = "".join(t.text or "" for t in windows.iter() if t.tag.endswith("text"))
        self.assertIn("DiffInd", labels)
        self.assertTrue(os.path.exists(os.path.join(OUT, "tiles", "box_radius_DiffInd.png")))
        for png in ("pareto_box.png", "crops_box.png", "windows_box.png"):
            with open(os.path.join(OUT, png), "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        md = open(os.path.join(OUT, "bench.md")).read()
        self.assertIn("## Summary", md)
        self.assertIn("| bias | low-freq relMSE |", md)
        self.assertNotIn("changes the image's mean", md)
        self.assertIn("| auto |", md)
        html = open(os.path.join(OUT, "report.html")).read()
        for part in ("pareto_box.svg", "crops_box.png", "windows_box.png", "regression's window per pixel", "<table>"):
            self.assertIn(part, html)

    def test_resumes_after_an_interruption(self):
        journal = os.path.join(OUT, "bench.jsonl")
        lines = open(journal).read().splitlines()
        # Cut the run short: drop the last two measurements, leave a half-written line.
        with open(journal, "w") as f:
            f.write("\n".join(lines[:-2]) + "\n" + lines[-1][: len(lines[-1]) // 2])
        r = bench()
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn(f"resuming, {len(lines) - 2} measurements", r.stderr)
        b = json.load(open(os.path.join(OUT, "bench.json")))
        self.assertEqual(len(b["measurements"]), len(lines))

    def test_an_animation_frame_by_frame_with_a_window_and_online(self):
        # The still box's frames 1-5 (a seed per frame), references for frames 2-4 (the
        # scene does not move: the same reference for each).
        anim, out = os.path.join(WORK, "anim"), os.path.join(WORK, "anim_out")
        os.makedirs(os.path.join(anim, "still"))
        for f in range(1, 6):
            os.symlink(os.path.join(FIX, f"static_{f:04d}.exr"), os.path.join(anim, "still", f"still_4spp_{f:04d}.exr"))
        for f in (2, 3, 4):
            os.symlink(os.path.join(FIX, "static_ref_0003.exr"), os.path.join(anim, "still", f"reference_{f:04d}.exr"))
        r = subprocess.run([EXE, "bench", anim, "--out", out, "--filters", "auto"], capture_output=True, text=True,
                           timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("3 on animations", r.stdout)
        b = json.load(open(os.path.join(out, "bench.json")))
        rows = {m["setting"]: m for m in b["sequences"]}
        alone, window = rows["strength 1, frame by frame"], rows["strength 1, window of frames"]
        online = rows["strength 1, online"]
        for m in (alone, window, online):
            self.assertEqual((m["frames"], m["frames_scored"]), (5, 3))
            self.assertGreater(m["flicker"], 0)
            self.assertLess(m["flicker"], m["input_flicker"])
        self.assertLess(window["metrics"]["relmse"], 0.8 * alone["metrics"]["relmse"])
        self.assertLess(window["flicker"], alone["flicker"])
        self.assertLess(online["metrics"]["relmse"], alone["metrics"]["relmse"])  # a still scene: history helps
        md = open(os.path.join(out, "bench.md")).read()
        self.assertIn("## Animations: frame by frame, with a window of frames and online", md)
        self.assertIn("| still | 4 | auto | strength 1, window of frames | 3/5 |", md)
        self.assertIn("| still | 4 | auto | strength 1, online | 3/5 |", md)

    def test_bad_folder(self):
        r = subprocess.run([EXE, "bench", WORK, "--out", os.path.join(WORK, "x")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 1)
        self.assertIn("no DIR/<scene>/<scene>_<N>spp.exr", r.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
