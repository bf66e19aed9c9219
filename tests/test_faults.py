#!/usr/bin/env python3
"""The whole job under faults, on real Blender renders: output compressions, a full disk, a
read-only or missing folder, a kill in the middle of the write, an input replaced while it is
read, and memory over a sequence. Each case leaves the input as it was, and nothing under the
output name unless it is complete.

usage: test_faults.py CYCLES_FILTER FIXTURES_DIR SCRATCH_DIR
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import unittest

from cli_case import EXE, OUT, fx, out, read_bytes, run


def same_pixels(a, b, *channels):
    """idiff over every channel, or only `channels` (extracted with oiiotool)."""
    if channels:
        ch = ",".join(channels)
        a2, b2 = a + ".ch.exr", b + ".ch.exr"
        for src, dst in ((a, a2), (b, b2)):
            subprocess.run(["oiiotool", src, "--ch", ch, "-o", dst], check=True, capture_output=True)
        a, b = a2, b2
    return subprocess.run(["idiff", "-a", "-fail", "0", "-warn", "0", a, b], capture_output=True).returncode == 0


def header(path):
    return subprocess.run(["iinfo", "-v", path], capture_output=True, text=True).stdout


class Mount:
    """A small tmpfs (root only; the test is skipped elsewhere)."""

    def __init__(self, path, options):
        self.path, self.options = path, options

    def __enter__(self):
        os.makedirs(self.path, exist_ok=True)
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", self.options, "tmpfs", self.path], capture_output=True)
        if r.returncode != 0:
            raise unittest.SkipTest("cannot mount a tmpfs here: " + r.stderr.decode().strip())
        return self.path

    def __exit__(self, *exc):
        subprocess.run(["umount", self.path], check=True)


class Faults(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(OUT, ignore_errors=True)
        os.makedirs(OUT)
        # A larger render, so that the write lasts long enough to be interrupted: the fixture
        # scaled up, every channel, as ZIP like Blender writes it.
        cls.big = out("big.exr")
        subprocess.run(["oiiotool", fx("box_4spp.exr"), "--resize", "1024x1024", "--compression", "zip",
                        "-o", cls.big], check=True, capture_output=True)
        cls.big_other = out("big_other.exr")
        subprocess.run(["oiiotool", fx("box_16spp.exr"), "--resize", "1024x1024", "--compression", "zip",
                        "-o", cls.big_other], check=True, capture_output=True)

    def test_every_compression_keeps_every_pixel(self):
        base = out("c_input.exr")
        r = run(fx("glass_4spp.exr"), "-o", base, "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn('compression: "zip"', header(base))  # the input's own
        for c, level in (("none", 0), ("rle", 0), ("zips", 0), ("zip", 1), ("zip", 12), ("piz", 0)):
            path = out(f"c_{c}_{level}.exr")
            r = run(fx("glass_4spp.exr"), "-o", path, "-q", "--compression", c, "--zip-level", str(level))
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn(f'compression: "{c}"', header(path))
            self.assertTrue(same_pixels(base, path), f"{c} {level}")
            # And our own reader decodes each the same: its Combined scores 0 against the first.
            r = run("--compare", path, "--reference", base, "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(json.loads(r.stdout)["metrics"]["relmse"], 0.0, c)
        self.assertLess(os.path.getsize(out("c_zip_12.exr")), os.path.getsize(out("c_none_0.exr")))
        # A plain RGB reference of few channels, in each codec OpenEXR Core decodes for us.
        combined = ",".join(f"ViewLayer.Combined.{c}" for c in "RGB")
        scores = set()
        for c in ("zip", "piz", "rle", "none"):
            ref = out(f"ref_rgb_{c}.exr")
            subprocess.run(["oiiotool", fx("box_reference.exr"), "--ch", combined, "--chnames", "R,G,B",
                            "--compression", c, "-o", ref], check=True, capture_output=True)
            r = run("--compare", fx("box_4spp.exr"), "--reference", ref, "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            scores.add(json.loads(r.stdout)["metrics"]["relmse"])
        self.assertEqual(len(scores), 1, scores)
        r = run(fx("glass_4spp.exr"), "-o", out("c_bad.exr"), "--compression", "dwaa")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--compression", r.stderr)

    def test_half_input_written_back_as_half(self):
        path = out("half_out.exr")
        r = run(fx("box_half_albedo.exr"), "-o", path, "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        # Channels the denoiser did not touch come through bit for bit.
        self.assertTrue(same_pixels(fx("box_half_albedo.exr"), path, "ViewLayer.Denoising Albedo.R",
                                    "ViewLayer.Denoising Normal.X", "ViewLayer.Combined.A"))
        self.assertIn("half", header(path).splitlines()[1])

    def test_full_disk_fails_cleanly(self):
        before = read_bytes(fx("box_4spp.exr"))
        with Mount(out("small_disk"), "size=128k") as disk:
            target = os.path.join(disk, "x.exr")
            r = run(fx("box_4spp.exr"), "-o", target, "-q", "--compression", "none")
            self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
            self.assertIn(target, r.stderr)
            self.assertEqual(os.listdir(disk), [])  # no output, no temporary
        self.assertEqual(read_bytes(fx("box_4spp.exr")), before)

    def test_read_only_or_missing_folder_fails_cleanly(self):
        with Mount(out("ro_disk"), "size=1m,ro") as disk:
            target = os.path.join(disk, "x.exr")
            r = run(fx("box_4spp.exr"), "-o", target, "-q")
            self.assertEqual(r.returncode, 1)
            self.assertIn(target, r.stderr)
            self.assertIn("Read-only", r.stderr)
        target = out("no/such/folder/x.exr")
        r = run(fx("box_4spp.exr"), "-o", target, "-q")
        self.assertEqual(r.returncode, 1)
        self.assertIn(target, r.stderr)
        self.assertFalse(os.path.exists(out("no")))

    def test_killed_mid_write_leaves_no_output(self):
        folder = out("killed")
        os.makedirs(folder)
        target = os.path.join(folder, "x.exr")
        before = read_bytes(self.big)
        p = subprocess.Popen([EXE, self.big, "-o", target, "-q"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        deadline = time.time() + 300
        while not any(".partial-" in f for f in os.listdir(folder)) and p.poll() is None and time.time() < deadline:
            time.sleep(0.002)
        self.assertIsNone(p.poll(), "the run ended before its write could be interrupted")
        p.send_signal(signal.SIGKILL)
        p.wait()
        self.assertFalse(os.path.exists(target))  # only the temporary, never the output name
        self.assertEqual(read_bytes(self.big), before)
        # A later run over the same folder finishes and leaves a valid file.
        r = run(self.big, "-o", target, "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("Noisy Image", header(target))

    def test_input_replaced_while_read(self):
        # The input is replaced (renamed over, as a render farm's copy does) while the denoiser
        # runs: the output is that of one file, whole, never a mix of the two.
        src = out("moving.exr")
        shutil.copy(self.big, src)
        target = out("moving_out.exr")
        p = subprocess.Popen([EXE, src, "-o", target, "-q"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
        time.sleep(0.5)
        shutil.copy(self.big_other, src + ".new")
        os.replace(src + ".new", src)
        _, err = p.communicate(timeout=600)
        self.assertEqual(read_bytes(src), read_bytes(self.big_other))  # the new file, untouched
        if p.returncode != 0:  # refused: then with a message and no output
            self.assertIn(src, err)
            self.assertFalse(os.path.exists(target))
            return
        noisy = ["ViewLayer.Noisy Image.R", "ViewLayer.Noisy Image.G", "ViewLayer.Noisy Image.B"]
        passed = ["ViewLayer.DiffInd.R", "ViewLayer.GlossInd.G", "ViewLayer.Denoising Albedo.B"]
        combined = ["ViewLayer.Combined.R", "ViewLayer.Combined.G", "ViewLayer.Combined.B"]
        subprocess.run(["oiiotool", target, "--ch", ",".join(noisy + passed), "--chnames",
                        ",".join(combined + passed), "-o", out("moving_seen.exr")], check=True)
        seen = [same_pixels(out("moving_seen.exr"), f, *(combined + passed)) for f in (self.big, self.big_other)]
        self.assertEqual(sum(seen), 1, "the output mixes the two files")

    def test_sequence_memory_is_flat(self):
        # 100 frames of a small render: the peak after frame 100 is within 5% of that after 10.
        if "ASAN_OPTIONS" in os.environ:  # tests/run.sh's AddressSanitizer pass
            self.skipTest("AddressSanitizer holds freed memory in quarantine: the RSS is its, not ours")
        frames = out("frames")
        os.makedirs(frames)
        for i in range(100):
            os.link(fx("box_4spp.exr"), os.path.join(frames, f"f{i:03d}.exr"))
        names = sorted(os.path.join(frames, f) for f in os.listdir(frames))
        peaks = []
        for n in (10, 100):
            r = run(*names[:n], "-o", out(f"seq{n}/"), "-q", "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            reps, text, dec = [], r.stdout.strip(), json.JSONDecoder()
            while text:
                rep, end = dec.raw_decode(text)
                reps.append(rep)
                text = text[end:].strip()
            self.assertEqual(len(reps), n)
            peaks.append(reps[-1]["peak_rss_mib"])
        self.assertLessEqual(peaks[1], 1.05 * peaks[0], peaks)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
