#!/usr/bin/python3
"""Checks that a trained model keeps a face, moves and varies, the way issue 3 defines it.

For every track of a split, frame 0 is the reference: `suhmo generate` makes S samples of N frames.
Reported: inter-ocular distance (IOD) relative to the reference (min, max over all frames),
mean per-frame landmark speed divided by the frame's IOD, against the same measure on the real
tracks of the split, and the mean distance between samples of the same reference.

    /usr/bin/python3 scripts/motion_check.py RUNDIR [--data DIR] [--split test] [--frames 400] [--samples 4]
"""
import argparse, csv, os, subprocess, sys, tempfile
import numpy as np


def iod(x):  # x: [..., 68, 2]
    return np.linalg.norm(x[..., 36:42, :].mean(-2) - x[..., 42:48, :].mean(-2), axis=-1)


def speed_per_iod(x):  # x: [T, 68, 2] -> per-frame mean landmark speed / IOD
    return np.linalg.norm(np.diff(x, axis=0), axis=-1).mean(-1) / iod(x[1:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('run')
    ap.add_argument('--data', default=os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'data', 'landmarks'))
    ap.add_argument('--split', default='test')
    ap.add_argument('--frames', type=int, default=400)
    ap.add_argument('--samples', type=int, default=4)
    ap.add_argument('--binary', default=os.path.join(os.path.dirname(__file__), '..', 'build', 'suhmo'))
    a = ap.parse_args()
    with open(os.path.join(a.data, 'manifest.csv')) as f:
        files = [r['file'] for r in csv.DictReader(f) if r['split'] == a.split]
    ratios, gen_speed, real_speed, spread = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k, name in enumerate(files):
            ref = os.path.join(a.data, name)
            out = os.path.join(tmp, f'g{k}.npy')
            subprocess.run([a.binary, 'generate', '--model', a.run, '--reference', ref, '--frames', str(a.frames),
                            '--samples', str(a.samples), '--seed', str(k + 1), '--out', out],
                           check=True, stdout=subprocess.DEVNULL)
            g = np.load(out).astype(np.float64)
            real = np.load(ref).astype(np.float64)
            ratios.append(iod(g) / iod(g[:, :1]))
            gen_speed.append(np.mean([speed_per_iod(s).mean() for s in g]))
            real_speed.append(speed_per_iod(real).mean())
            d = [np.linalg.norm(g[i] - g[j], axis=-1).mean() / iod(g[i, 0]) for i in range(len(g)) for j in range(i + 1, len(g))]
            spread.append(np.mean(d))
    r = np.concatenate([x.ravel() for x in ratios])
    print(f'references: {len(files)} ({a.split}), {a.samples} samples x {a.frames} frames each')
    print(f'IOD / reference IOD: min {r.min():.2f}, max {r.max():.2f}, 1st-99th percentile {np.percentile(r, 1):.2f}..{np.percentile(r, 99):.2f}')
    blocks = np.stack([x for x in ratios])  # refs, S, T
    for b in range(0, a.frames + 1, 100):
        sl = blocks[:, :, b:b + 100]
        print(f'  frames {b:4d}-{b + 99:4d}: IOD ratio {sl.min():.2f}..{sl.max():.2f}')
    gs, rs = np.mean(gen_speed), np.mean(real_speed)
    print(f'mean speed / IOD per frame: generated {gs:.4f}, real {rs:.4f}, ratio {gs / rs:.2f}')
    print(f'mean distance between samples of one reference: {np.mean(spread):.3f} IOD')
    ok = 0.7 <= r.min() and r.max() <= 1.4 and 0.5 <= gs / rs <= 2 and np.mean(spread) > 0.01
    print('criteria (IOD 0.7-1.4x, speed 0.5-2x, samples differ):', 'met' if ok else 'NOT met')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
