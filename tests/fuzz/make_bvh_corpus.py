#!/usr/bin/env python3
"""Writes the seed corpus of the bvh fuzz target (tests/fuzz/corpus/bvh/): small soups
of the shapes that break BVH code: identical triangles, a flat scene, 1e-30 and 1e30
coordinates, coincident centroids, a huge triangle over tiny ones, NaN and infinity.
Run once; the files are committed."""
import os
import random
import struct

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "bvh")
os.makedirs(out, exist_ok=True)
rng = random.Random(7)


def write(name, mode, tris):
    with open(os.path.join(out, name), "wb") as f:
        f.write(bytes([mode]))
        for t in tris:
            f.write(struct.pack("<9f", *t))


def soup(n, scale=1.0, off=0.0):
    return [[off + scale * rng.random() for _ in range(9)] for _ in range(n)]


write("random_sweep", 1, soup(64))
write("random_median_area", 3, soup(100))
write("identical_binned", 2, [[0, 0, 0, 1, 0, 0, 0, 1, 0]] * 50)
write("flat", 4, [t[:2] + [0] + t[3:5] + [0] + t[6:8] + [0] for t in soup(80)])
write("tiny", 5, soup(60, 1e-30))
write("huge", 7, soup(60, 1e30, -5e29))
write("one_centroid", 8, [[-r, -r, 0, r, -r, 0, 0, r, 0] for r in (rng.random() for _ in range(70))])
write("stadium", 1, [[-1e3, -1, -1e3, 1e3, -1, -1e3, 1e3, -1, 1e3]] + soup(60, 0.01))
write("nan", 0, [[0, 0, 0, float("nan"), 0, 0, 0, 1, 0]] + soup(3))
write("inf", 0, soup(3) + [[0, 0, 0, float("inf"), 0, 0, 0, 1, 0]])
write("points", 6, [[1, 2, 3] * 3] * 20)
