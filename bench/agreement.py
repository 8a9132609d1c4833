"""Agreement of two renders of one scene: mean and 12 × 12-cell relative
differences per channel (the Done-when of the real-scenes issue).

Run with any Python that has numpy and mitsuba (the anchor's virtualenv):
    $MITSUBA_VENV/bin/python bench/agreement.py A.exr B.exr [--cell 12]
Prints the mean of each, the relative difference of the means, and the
worst and 99th-percentile cell differences (cells whose mean is below
1% of the image mean are left out: their relative error is noise).
"""
import argparse

import mitsuba as mi
import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("a")
ap.add_argument("b")
ap.add_argument("--cell", type=int, default=12)
args = ap.parse_args()
mi.set_variant("scalar_rgb")
a = np.array(mi.Bitmap(args.a), dtype=np.float64)[..., :3]
b = np.array(mi.Bitmap(args.b), dtype=np.float64)[..., :3]
assert a.shape == b.shape, (a.shape, b.shape)
ma, mb = a.mean(axis=(0, 1)), b.mean(axis=(0, 1))
print("mean a", np.round(ma, 5), "b", np.round(mb, 5), "rel diff %", np.round(100 * (ma / mb - 1), 3))
c = args.cell
h, w = a.shape[0] // c * c, a.shape[1] // c * c
ca = a[:h, :w].reshape(h // c, c, w // c, c, 3).mean(axis=(1, 3))
cb = b[:h, :w].reshape(h // c, c, w // c, c, 3).mean(axis=(1, 3))
keep = cb > 0.01 * mb
rel = np.abs(ca / np.where(cb > 0, cb, 1) - 1)[keep]
print("cells %dx%d: %d kept; worst rel diff %.3f%%, 99th pct %.3f%%, mean %.3f%%"
      % (c, c, keep.sum(), 100 * rel.max(), 100 * np.percentile(rel, 99), 100 * rel.mean()))
