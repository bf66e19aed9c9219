#!/usr/bin/env python3
"""cycles-filter --temporal window and online on real Blender animations: frames rendered with the
Vector pass and a seed per frame (samples/render.py --frames).

usage: test_temporal.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR

The fixtures: static_0001-0005 (the Cornell box, nothing moving, 64 px, 4 spp) and
static_ref_0003 (256 spp); moving_0001-0003 (a cube sliding, the camera panning, 64 px,
4 spp) and moving_ref_0002 (256 spp).
"""
import json
import os
import shutil
import subprocess
import sys
import unittest

from cli_case import fx, out, run


def score(path, reference):
    """relMSE of a file's Combined against a reference (cycles-filter --compare --json)."""
    r = run("--compare", path, "--reference", reference, "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["metrics"]["relmse"]


def same_pixels(a, b):
    """idiff: every channel of a and b equal to the bit."""
    r = subprocess.run(["idiff", "-a", "-fail", "0", "-warn", "0", a, b], capture_output=True, text=True)
    return r.returncode == 0


def copy_frames(stem, frames, folder):
    """Fixture frames `stem`_NNNN.exr copied into a scratch folder; the pattern there."""
    os.makedirs(folder, exist_ok=True)
    for f in frames:
        shutil.copy(fx(f"{stem}_{f:04d}.exr"), os.path.join(folder, f"{stem}_{f:04d}.exr"))
    return os.path.join(folder, f"{stem}_####.exr")


def reports(stdout):
    """The JSON objects cycles-filter --json printed, one per frame."""
    return [json.loads(x) for x in stdout.replace("}\n{", "}\x00{").split("\x00")]


class Window(unittest.TestCase):
    def test_a_still_scene_converges_as_the_window_grows(self):
        errors = []
        for k in (0, 1, 2):
            target = out(f"still_k{k}/o_####.exr")
            r = run(fx("static_####.exr"), "-o", target, "-q", "--temporal", "window", "--window", str(k))
            self.assertEqual(r.returncode, 0, r.stderr)
            errors.append(score(out(f"still_k{k}/o_0003.exr"), fx("static_ref_0003.exr")))
        self.assertLess(errors[1], 0.8 * errors[0], errors)
        self.assertLess(errors[2], errors[1], errors)

    def test_the_moving_sample_against_frame_by_frame(self):
        r = run(fx("moving_####.exr"), "-o", out("moving_w/o_####.exr"), "-q", "--temporal", "window", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        window = reports(r.stdout)[1]["layers"][0]["window"]  # frame 2: frames 1 and 3 either side
        self.assertTrue(window["used"])
        self.assertEqual([n["offset"] for n in window["frames"]], [-1, 1])
        for n in window["frames"]:  # the cube uncovers and covers: rejected, and counted
            self.assertGreater(n["rejected"]["other_surface"], 0)
            self.assertGreater(n["kept"], 0.7 * 64 * 64)
        self.assertGreater(window["mean_samples"], 2.0)
        r = run(fx("moving_####.exr"), "-o", out("moving_off/o_####.exr"), "-q", "--temporal", "off")
        self.assertEqual(r.returncode, 0, r.stderr)
        ref = fx("moving_ref_0002.exr")
        alone, windowed = score(out("moving_off/o_0002.exr"), ref), score(out("moving_w/o_0002.exr"), ref)
        self.assertLess(windowed, 0.95 * alone, (windowed, alone))

    def test_flicker_is_reported_against_a_reference_sequence(self):
        # The reference pattern has frame 2 only: frames 1 and 3 have no reference and are
        # not scored, frame 2 has no scored frame before it, so no flicker.
        r = run(fx("moving_####.exr"), "-o", out("scored/o_####.exr"), "-q", "--json",
                "--reference", fx("moving_ref_####.exr"))
        self.assertEqual(r.returncode, 1)  # the missing reference frames are errors, named
        self.assertIn("moving_ref_0001.exr", r.stderr)
        # Two frames of one reference: the flicker between them is 0 for the reference.
        pattern = copy_frames("static", [2, 3], out("flicker"))
        for f in (2, 3):
            shutil.copy(fx("static_ref_0003.exr"), out(f"flicker/ref_{f:04d}.exr"))
        r = run(pattern, "-o", out("flicker_out/o_####.exr"), "-q", "--temporal", "off",
                "--reference", out("flicker/ref_####.exr"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("flicker", r.stdout)
        self.assertIn("sequence: 2 frames scored", r.stdout)

    def test_a_missing_vector_pass_falls_back_with_a_warning(self):
        folder = out("novector")
        os.makedirs(folder)
        for f in (1, 2, 3):  # renders without a Vector pass, as frames
            shutil.copy(fx("box_4spp.exr"), os.path.join(folder, f"b_{f:04d}.exr"))
        pattern = os.path.join(folder, "b_####.exr")
        r = run(pattern, "-o", out("novector_w/o_####.exr"), "-q", "--temporal", "window")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("no Vector pass: the frame is denoised alone", r.stderr)
        r = run(pattern, "-o", out("novector_off/o_####.exr"), "-q", "--temporal", "off")
        self.assertEqual(r.returncode, 0, r.stderr)
        for f in (1, 2, 3):
            self.assertTrue(same_pixels(out(f"novector_w/o_{f:04d}.exr"), out(f"novector_off/o_{f:04d}.exr")))

    def test_a_truncated_neighbour_is_left_out_and_named(self):
        pattern = copy_frames("moving", [1, 2, 3], out("truncated"))
        broken = out("truncated/moving_0003.exr")
        with open(broken, "r+b") as f:
            f.truncate(os.path.getsize(broken) // 2)
        r = run(pattern, "-o", out("truncated_out/o_####.exr"), "-q", "--temporal", "window")
        self.assertEqual(r.returncode, 1)  # frame 3 itself cannot be denoised
        self.assertIn("moving_0003.exr", r.stderr)
        self.assertIn("left out of the window", r.stderr)
        for f in (1, 2):  # the frames around it are, without it
            self.assertTrue(os.path.exists(out(f"truncated_out/o_{f:04d}.exr")))
        self.assertFalse(os.path.exists(out("truncated_out/o_0003.exr")))

    def test_shards_read_their_neighbours_and_resume_writes_what_is_missing(self):
        pattern = copy_frames("moving", [1, 2, 3], out("shards"))
        inputs = {f: os.stat(out(f"shards/moving_{f:04d}.exr")).st_mtime_ns for f in (1, 2, 3)}
        whole = out("shards_whole/o_####.exr")
        r = run(pattern, "-o", whole, "-q", "--temporal", "window")
        self.assertEqual(r.returncode, 0, r.stderr)
        target = out("shards_out/o_####.exr")
        r = run(pattern, "-o", target, "-q", "--temporal", "window", "--shard", "2/2")
        self.assertEqual(r.returncode, 0, r.stderr)
        written = sorted(os.listdir(out("shards_out")))
        self.assertEqual(written, ["o_0002.exr", "o_0003.exr"])  # the second of two shares of three
        # The shard's frames are the whole run's: frame 1, outside the shard, was read.
        for name in written:
            self.assertTrue(same_pixels(out(f"shards_out/{name}"), out(f"shards_whole/{name}")), name)
        # Resume writes exactly the frame missing, and leaves those there as they are.
        before = {name: os.stat(out(f"shards_out/{name}")).st_mtime_ns for name in written}
        r = run(pattern, "-o", target, "-q", "--temporal", "window", "--resume")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.count("up to date"), 2, r.stdout)
        self.assertIn("moving_0001.exr ->", r.stdout)
        for name, t in before.items():
            self.assertEqual(os.stat(out(f"shards_out/{name}")).st_mtime_ns, t)
        self.assertEqual(sorted(os.listdir(out("shards_out"))), ["o_0001.exr", "o_0002.exr", "o_0003.exr"])
        for f in (1, 2, 3):
            self.assertTrue(same_pixels(out(f"shards_out/o_{f:04d}.exr"), out(f"shards_whole/o_{f:04d}.exr")))
        # A window's output is not up to date for a run without one.
        r = run(pattern, "-o", target, "-q", "--temporal", "off", "--resume")
        self.assertEqual(r.stdout.count("up to date"), 0, r.stdout)
        # The inputs, neighbours included, were never written.
        for f, t in inputs.items():
            self.assertEqual(os.stat(out(f"shards/moving_{f:04d}.exr")).st_mtime_ns, t)


class ByTheCamera(unittest.TestCase):
    """moving_blur: the moving sample rendered with motion blur on, whose Vector pass Blender
    fills with zeros; each header carries the frame's camera (the add-on's note)."""

    def test_a_window_and_online_reproject_by_the_cameras(self):
        for mode in ("window", "online"):
            r = run(fx("moving_blur_####.exr"), "-o", out(f"blur_{mode}/o_####.exr"), "-q", "--temporal", mode,
                    "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            w = reports(r.stdout)[1]["layers"][0]["window"]  # frame 2
            self.assertTrue(w["used"], w)
            self.assertEqual(w["motion"], "camera")
            self.assertTrue(any("reprojected by the cameras" in m for m in w["warnings"]), w["warnings"])
            for n in w["frames"]:  # the world around the box has no depth, so no motion by the cameras
                self.assertGreater(n["rejected"]["vector"], 0, n)
                self.assertGreater(n["kept"], 0.6 * (n["kept"] + n["rejected"]["other_surface"]), n)
                self.assertGreater(n["rejected"]["other_surface"], 0, n)  # the cube does not stand still
            self.assertEqual([n["offset"] for n in w["frames"]], [-1, 1] if mode == "window" else [-1])
        # The frames rendered without motion blur reproject by their vectors.
        r = run(fx("moving_####.exr"), "-o", out("blur_vectors/o_####.exr"), "-q", "--temporal", "window", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(reports(r.stdout)[1]["layers"][0]["window"]["motion"], "vector")

    def test_orthographic_equirectangular_and_fisheye_cameras_reproject_and_a_mirror_ball_leaves_the_frame_alone(self):
        for name in ("ortho", "pano", "fisheye"):
            r = run(fx(f"moving_{name}_blur_####.exr"), "-o", out(f"blur_{name}/o_####.exr"), "-q", "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            w = reports(r.stdout)[1]["layers"][0]["window"]
            self.assertTrue(w["used"], (name, w))
            self.assertEqual(w["motion"], "camera")
            for n in w["frames"]:
                self.assertGreater(n["kept"], 0.6 * (n["kept"] + n["rejected"]["other_surface"]), (name, n))
        # A mirror ball's matrix is a perspective one's, which is not how it sees, and its note
        # gives nothing else.
        r = run(fx("moving_mirrorball_blur_####.exr"), "-o", out("blur_mirrorball/o_####.exr"), "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        w = reports(r.stdout)[1]["layers"][0]["window"]
        self.assertFalse(w["used"], w)
        self.assertNotIn("motion", w)
        self.assertTrue(any("a mirror ball" in m for m in w["warnings"]), w["warnings"])

    def test_a_fisheyes_vector_pass_is_read_as_its_image_moves(self):
        # Blender 3.4 writes a fisheye's Vector pass mirrored left to right (camera_motion.h);
        # read as written, it fetches many of frame 2's samples from another surface.
        r = run(fx("moving_fisheye_####.exr"), "-o", out("fisheye/o_####.exr"), "-q", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        w = reports(r.stdout)[1]["layers"][0]["window"]
        self.assertEqual(w["motion"], "vector")
        for n in w["frames"]:
            self.assertLess(n["rejected"]["other_surface"], 0.04 * n["kept"], n)


class Online(unittest.TestCase):
    def test_a_still_scene_converges_as_the_history_grows(self):
        r = run(fx("static_####.exr"), "-o", out("online_still/o_####.exr"), "-q", "--temporal", "online",
                "--history", "8", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        windows = [rep["layers"][0]["window"] for rep in reports(r.stdout)]
        self.assertEqual([w["history"] for w in windows], [8] * 5)
        self.assertFalse(windows[0]["used"])  # the first frame has no history
        self.assertEqual(windows[0]["frames"], [])
        means = [w["mean_samples"] for w in windows[1:]]
        for w in windows[1:]:  # only ever the frame before, once
            self.assertEqual([n["offset"] for n in w["frames"]], [-1])
        for a, b in zip(means, means[1:]):  # the history holds one frame more each frame
            self.assertGreater(b, a + 0.5, means)
        r = run(fx("static_####.exr"), "-o", out("online_still_off/o_####.exr"), "-q", "--temporal", "off")
        self.assertEqual(r.returncode, 0, r.stderr)
        ref = fx("static_ref_0003.exr")
        alone, online = score(out("online_still_off/o_0003.exr"), ref), score(out("online_still/o_0003.exr"), ref)
        self.assertLess(online, 0.8 * alone, (online, alone))

    def test_history_is_for_online_only(self):
        r = run(fx("moving_####.exr"), "-o", out("online_usage/o_####.exr"), "--temporal", "window",
                "--history", "4")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--history is the length of --temporal online's history", r.stderr)
        self.assertFalse(os.path.exists(out("online_usage")))
        r = run(fx("moving_####.exr"), "-o", out("online_usage/o_####.exr"), "-q", "--history", "4", "--json",
                "--frames", "1-2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(reports(r.stdout)[1]["layers"][0]["window"]["history"], 4)  # --history alone: online

    def test_the_default_history_and_the_settings_record(self):
        r = run(fx("moving_####.exr"), "-o", out("online_moving/o_####.exr"), "-q", "--temporal", "online", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        w = reports(r.stdout)[2]["layers"][0]["window"]
        self.assertEqual(w["history"], 2)
        self.assertGreater(w["frames"][0]["rejected"]["other_surface"], 0)  # the cube moved
        self.assertGreater(w["mean_samples"], 1.5)
        # An online output is up to date for the same run, not for a window's.
        r = run(fx("moving_####.exr"), "-o", out("online_moving/o_####.exr"), "-q", "--temporal", "online", "--resume")
        self.assertEqual(r.stdout.count("up to date"), 3, r.stdout)
        r = run(fx("moving_####.exr"), "-o", out("online_moving/o_####.exr"), "-q", "--resume")
        self.assertEqual(r.stdout.count("up to date"), 0, r.stdout)

    def test_a_shard_starts_from_the_frame_before_it(self):
        pattern = copy_frames("static", [1, 2, 3], out("online_shards"))
        r = run(pattern, "-o", out("online_shard/o_####.exr"), "-q", "--temporal", "online", "--shard", "2/2",
                "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(sorted(os.listdir(out("online_shard"))), ["o_0002.exr", "o_0003.exr"])
        first = reports(r.stdout)[0]["layers"][0]["window"]  # frame 2: frame 1's own samples, read
        self.assertTrue(first["used"])
        self.assertEqual([n["offset"] for n in first["frames"]], [-1])
        r = run(pattern, "-o", out("online_whole/o_####.exr"), "-q", "--temporal", "online")
        self.assertEqual(r.returncode, 0, r.stderr)
        # Frame 2 is the whole run's (its history is frame 1 alone either way); frame 3's
        # history holds frames 1 and 2 in both runs too.
        for f in (2, 3):
            self.assertTrue(same_pixels(out(f"online_shard/o_{f:04d}.exr"), out(f"online_whole/o_{f:04d}.exr")))


if __name__ == "__main__":
    shutil.rmtree(out(""), ignore_errors=True)
    os.makedirs(out(""), exist_ok=True)
    unittest.main(argv=[sys.argv[0], "-v"])
