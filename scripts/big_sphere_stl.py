#!/usr/bin/env python3
"""Writes a closed UV sphere as a binary STL with about N triangles (docs/robustness.md, limits).

    python3 scripts/big_sphere_stl.py N OUT.stl [RADIUS_MM]

Triangles = 2 * s * (s - 1) for s segments around and s rings (poles as fans); radius 40 mm by
default, centred at (0, 0, R) so it stands on the bed.
"""
import math
import struct
import sys

import numpy as np

n, out = int(sys.argv[1]), sys.argv[2]
r = float(sys.argv[3]) if len(sys.argv) > 3 else 40.0
s = max(3, int(round((1 + math.sqrt(1 + 2 * n)) / 2)))
theta = np.linspace(0, math.pi, s + 1)  # rings, pole to pole
phi = np.linspace(0, 2 * math.pi, s + 1)[:-1]
T, P = np.meshgrid(theta[1:-1], phi, indexing="ij")
ring = np.stack([r * np.sin(T) * np.cos(P), r * np.sin(T) * np.sin(P), r + r * np.cos(T)], -1)
top, bottom = np.array([0, 0, 2 * r]), np.array([0, 0, 0.0])
tris = []
j = np.arange(s)
k = (j + 1) % s
# Cap fans (outward: counter-clockwise seen from outside).
tris.append(np.stack([np.broadcast_to(top, (s, 3)), ring[0, j], ring[0, k]], 1))
tris.append(np.stack([np.broadcast_to(bottom, (s, 3)), ring[-1, k], ring[-1, j]], 1))
for i in range(ring.shape[0] - 1):
    a, b, c, d = ring[i, j], ring[i, k], ring[i + 1, j], ring[i + 1, k]
    tris.append(np.stack([a, c, b], 1))
    tris.append(np.stack([b, c, d], 1))
tri = np.concatenate(tris).astype("<f4")
rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
rec["v"] = tri
with open(out, "wb") as f:
    f.write(b"aggfab big sphere".ljust(80, b" "))
    f.write(struct.pack("<I", len(tri)))
    f.write(rec.tobytes())
print(len(tri))
