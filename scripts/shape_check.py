#!/usr/bin/env python3
"""Quick shape and speed check of generated landmark sequences against real data.

  shape_check.py DATA_DIR GEN.npy [GEN.npy ...]   (GEN: [samples, frames, 68, 2], pixels)

Per 40-frame block of every generated sequence:
  speed      mean per-frame landmark displacement / inter-ocular distance of the reference
             (frame 0), next to the same for the real test tracks;
  implaus.   share of frames whose Procrustes distance to the nearest of ~2000 train frames is
             above the 95th percentile of that distance for real test frames (real data: 0.05);
  nn-dist    mean of that distance.
And the rank test of the pose + expression space: a sequence generated there is
e^s R(θ)(S + E c) + t, inside a fixed linear span of 4 + 2K dimensions, so the singular values
of its stacked frames beyond 4 + 2K vanish; for free landmarks they do not.

Procrustes distance of two shapes as complex vectors z, w (centred, unit norm): sqrt(1 - |z^H w|^2).
"""
import csv
import os
import sys

import numpy as np


def unit_complex(frames):  # (..., 68, 2) -> (..., 68) complex, centred, unit norm
    z = frames[..., 0] + 1j * frames[..., 1]
    z = z - z.mean(axis=-1, keepdims=True)
    return z / np.linalg.norm(z, axis=-1, keepdims=True)


def nearest_distance(z, bank):  # z (F, 68), bank (N, 68)
    out = np.empty(len(z))
    for i in range(0, len(z), 2000):
        c = np.abs(np.conj(bank) @ z[i:i + 2000].T)  # (N, f)
        out[i:i + 2000] = np.sqrt(np.clip(1 - c.max(axis=0) ** 2, 0, None))
    return out


def iod(frame):
    return np.linalg.norm(frame[36:42].mean(axis=0) - frame[42:48].mean(axis=0))


def main():
    data, gens = sys.argv[1], sys.argv[2:]
    rows = list(csv.DictReader(open(os.path.join(data, "manifest.csv"))))
    load = lambda split: [np.load(os.path.join(data, r["file"])).astype(np.float64) for r in rows if r["split"] == split]
    train, test = load("train"), load("test")
    train_frames = np.concatenate([t[np.isfinite(t).all(axis=(1, 2))] for t in train])
    rng = np.random.default_rng(0)
    bank = unit_complex(train_frames[rng.choice(len(train_frames), 2000, replace=False)])
    test_frames = np.concatenate([t[np.isfinite(t).all(axis=(1, 2))] for t in test])
    real_d = nearest_distance(unit_complex(test_frames), bank)
    threshold = np.percentile(real_d, 95)
    speeds = []
    for t in test:
        f = t[np.isfinite(t).all(axis=(1, 2))]
        speeds.append(np.linalg.norm(np.diff(f, axis=0), axis=-1).mean(axis=-1) / iod(f[0]))
    print(f"real test: speed {np.concatenate(speeds).mean():.4f} IOD/frame, nn-dist mean {real_d.mean():.4f}, "
          f"95th percentile (threshold) {threshold:.4f}")
    all_d, all_sp, ranks = [], [], []
    for g in gens:
        x = np.load(g).astype(np.float64)  # (S, T, 68, 2)
        S, T = x.shape[:2]
        all_d.append(nearest_distance(unit_complex(x.reshape(-1, 68, 2)), bank).reshape(S, T))
        all_sp.append(np.stack([np.linalg.norm(np.diff(s, axis=0), axis=-1).mean(axis=-1) / iod(s[0]) for s in x]))  # (S, T-1)
        for s in x:
            flat = s.reshape(T, 136)
            sv = np.linalg.svd(flat - flat.mean(axis=0), compute_uv=False)
            ranks.append(int((sv > 1e-5 * sv[0]).sum()))
    d, sp = np.concatenate(all_d), np.concatenate(all_sp)
    S, T = d.shape
    print(f"{' '.join(gens)}: {S} sequences x {T} frames")
    print("  block      speed   implaus.  nn-dist")
    for b in range(1, T, 40):
        e = min(b + 40, T)
        print(f"  {b:4d}-{e - 1:4d}  {sp[:, b - 1:e - 1].mean():.4f}  {np.mean(d[:, b:e] > threshold):7.3f}  {d[:, b:e].mean():.4f}")
    print(f"  numerical rank of each sequence's centred frames (tolerance 1e-5 of the largest): {sorted(set(ranks))}")


if __name__ == "__main__":
    main()
