"""reroot(X_i, Y_i) == X_{i+1} on consecutive rows of one sequence of an export.
Needs torch and an export: HSI_SAMP_EXPORT=/tmp/samp python -m unittest samp.test_reroot"""

import os
import unittest

try:
    import torch
except ImportError:  # the default test path has no torch
    torch = None

from .loader import SampExport


@unittest.skipIf(torch is None or not os.environ.get("HSI_SAMP_EXPORT"), "needs torch and HSI_SAMP_EXPORT")
class RerootMatchesTheExport(unittest.TestCase):
    def test_next_input_is_the_rerooted_output(self):
        from .reroot import reroot

        data = SampExport(os.environ["HSI_SAMP_EXPORT"])
        x, y, _ = data.motionnet("train", shard=0)
        seq = data.sequence_ids("train", shard=0)
        frame = data.frame_ids("train", shard=0)
        same = [i for i in range(len(seq) - 1) if seq[i] == seq[i + 1] and frame[i] + 1 == frame[i + 1]]
        self.assertGreater(len(same), 100)
        xt = torch.tensor(x[same], dtype=torch.float64)
        yt = torch.tensor(y[same], dtype=torch.float64)
        nxt = torch.tensor(x[[i + 1 for i in same]], dtype=torch.float64)
        err = (reroot(xt, yt) - nxt).abs().max().item()
        self.assertLess(err, 1e-4, f"max |reroot(X_i, Y_i) - X_(i+1)| = {err}")
        # and it is not the identity: the raw output differs from the next input
        self.assertGreater((yt - nxt).abs().max().item(), 1e-2)
