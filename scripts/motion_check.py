#!/usr/bin/python3
"""Checks that a trained model keeps a face (inter-ocular distance), moves (speed) and varies (samples differ).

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


def measure(run, data, files, frames, samples, binary):
    """Generates `samples` x `frames` from frame 0 of every file; returns the issue-3 figures."""
    ratios, gen_speed, real_speed, spread = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k, name in enumerate(files):
            ref = os.path.join(data, name)
            out = os.path.join(tmp, f'g{k}.npy')
            subprocess.run([binary, 'generate', '--model', run, '--reference', ref, '--frames', str(frames),
                            '--samples', str(samples), '--seed', str(k + 1), '--out', out],
                           check=True, stdout=subprocess.DEVNULL)
            g = np.load(out).astype(np.float64)
            real = np.load(ref).astype(np.float64)
            ratios.append(iod(g) / iod(g[:, :1]))
            gen_speed.append(np.mean([speed_per_iod(s).mean() for s in g]))
            real_speed.append(speed_per_iod(real).mean())
            d = [np.linalg.norm(g[i] - g[j], axis=-1).mean() / iod(g[i, 0]) for i in range(len(g)) for j in range(i + 1, len(g))]
            spread.append(np.mean(d))
    r = np.concatenate([x.ravel() for x in ratios])
    gs, rs = np.mean(gen_speed), np.mean(real_speed)
    return {'ratios': np.stack(ratios), 'iod_min': r.min(), 'iod_max': r.max(), 'gen_speed': gs, 'real_speed': rs,
            'speed_ratio': gs / rs, 'spread': np.mean(spread),
            'met': bool(0.7 <= r.min() and r.max() <= 1.4 and 0.5 <= gs / rs <= 2 and np.mean(spread) > 0.01)}


def split_files(data, split):
    with open(os.path.join(data, 'manifest.csv')) as f:
        return [r['file'] for r in csv.DictReader(f) if r['split'] == split]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('run')
    ap.add_argument('--data', default=os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'data', 'landmarks'))
    ap.add_argument('--split', default='test')
    ap.add_argument('--frames', type=int, default=400)
    ap.add_argument('--samples', type=int, default=4)
    ap.add_argument('--binary', default=os.path.join(os.path.dirname(__file__), '..', 'build', 'suhmo'))
    a = ap.parse_args()
    files = split_files(a.data, a.split)
    m = measure(a.run, a.data, files, a.frames, a.samples, a.binary)
    r = m['ratios']
    print(f'references: {len(files)} ({a.split}), {a.samples} samples x {a.frames} frames each')
    print(f'IOD / reference IOD: min {r.min():.2f}, max {r.max():.2f}, 1st-99th percentile {np.percentile(r, 1):.2f}..{np.percentile(r, 99):.2f}')
    for b in range(0, a.frames + 1, 100):
        sl = r[:, :, b:b + 100]
        print(f'  frames {b:4d}-{b + 99:4d}: IOD ratio {sl.min():.2f}..{sl.max():.2f}')
    print(f"mean speed / IOD per frame: generated {m['gen_speed']:.4f}, real {m['real_speed']:.4f}, ratio {m['speed_ratio']:.2f}")
    print(f"mean distance between samples of one reference: {m['spread']:.3f} IOD")
    print('criteria (IOD 0.7-1.4x, speed 0.5-2x, samples differ):', 'met' if m['met'] else 'NOT met')
    return 0 if m['met'] else 1


if __name__ == '__main__':
    sys.exit(main())
