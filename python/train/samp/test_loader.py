"""Reads a small export made by `hsi dataset samp` (path in $HSI_SAMP_EXPORT); run by the
Rust test `dataset_samp_export_reads_in_python` with the standard library only."""

import os
import struct
import tempfile
import unittest

from samp import SampExport, read_safetensors


class LoaderTest(unittest.TestCase):
    def setUp(self):
        folder = os.environ.get("HSI_SAMP_EXPORT")
        if not folder:
            self.fail("set HSI_SAMP_EXPORT to an `hsi dataset samp` output folder")
        self.data = SampExport(folder)

    def test_layout_matches_samp(self):
        self.assertEqual(self.data.state_dim, 647)
        self.assertEqual(self.data.voxel_dim, 2048)
        self.assertEqual(self.data.sections["contacts"], (447, 5))
        self.assertEqual(self.data.sections["goal"], (504, 143))

    def test_rows_and_shapes(self):
        total = 0
        for split in ("train", "test"):
            for k in range(len(self.data.shards(split))):
                x, y, i = self.data.motionnet(split, k)
                n = len(x) // 647 if hasattr(x, "typecode") else x.shape[0]
                total += n
                self.assertEqual(len(i) if hasattr(i, "typecode") else i.size, n * 2048)
        self.assertEqual(total, sum(self.data.metadata["report"]["rows"]))

    def test_pivot_key_is_the_root(self):
        # Trajectory key 6's position is (0, 0) and its direction (0, 1) in every row.
        x, _, _ = self.data.motionnet("train", 0)
        off = self.data.sections["trajectory"][0] + 6 * 9
        flat = x if hasattr(x, "typecode") else x.reshape(-1)
        for row in range(0, len(flat) // 647, 97):
            k = flat[row * 647 + off: row * 647 + off + 4]
            self.assertAlmostEqual(k[0], 0.0, places=5)
            self.assertAlmostEqual(k[1], 0.0, places=5)
            self.assertAlmostEqual(k[3], 1.0, places=5)

    def test_windows_stay_inside_sequences(self):
        windows = list(self.data.windows("train", 60))
        self.assertGreater(len(windows), 0)
        for k, start in windows[:20]:
            seq = self.data.sequence_ids("train", k)
            self.assertEqual(seq[start], seq[start + 59])

    def test_goalnet_and_norms(self):
        x, y = self.data.goalnet("train")
        self.assertEqual(len(y) % 6 if hasattr(y, "typecode") else y.shape[1] % 6, 0)
        norms = self.data.norms()
        self.assertEqual(len(norms["x1std"]), 647)
        self.assertTrue(all(s > 0 for s in norms["x1std"]))

    def test_malformed_files_name_the_file(self):
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "bad.safetensors")
            with open(bad, "wb") as f:
                f.write(struct.pack("<Q", 10) + b"not json!!")
            with self.assertRaises(ValueError) as e:
                read_safetensors(bad)
            self.assertIn("bad.safetensors", str(e.exception))
            with self.assertRaises(FileNotFoundError):
                SampExport(d)


if __name__ == "__main__":
    unittest.main()
