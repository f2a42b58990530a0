#!/usr/bin/python3
"""Picks the snapshot of a run (suhmo train --keep-every N) that best keeps a face and moves like
the data, measured on references from the TRAINING split (never the test split, which is kept
for the final report). GAN training does not improve monotonically, so the last checkpoint is
often not the best one.

Score of a snapshot (lower is better): the worst of |log(IOD ratio)| over all frames relative to
log(1.4), and |log(speed ratio)| relative to log(2); a score <= 1 means the face keeps its size
(IOD within a factor 1.4 of the reference's) and moves at a real speed (within a factor 2) on those
references.

    /usr/bin/python3 scripts/select_snapshot.py RUNDIR [--data DIR] [--split train] [--refs 6]
                                                [--samples 2] [--frames 400] [--copy-to DIR]
"""
import argparse, math, os, shutil, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import motion_check  # noqa: E402


def score(m):
    iod = max(abs(math.log(m['iod_min'])) / math.log(1 / 0.7), abs(math.log(m['iod_max'])) / math.log(1.4))
    speed = abs(math.log(m['speed_ratio'])) / math.log(2)
    return max(iod, speed)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('run')
    ap.add_argument('--data', default=os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'data', 'landmarks'))
    ap.add_argument('--split', default='train')
    ap.add_argument('--refs', type=int, default=6, help='references: every k-th track of the split, this many')
    ap.add_argument('--samples', type=int, default=2)
    ap.add_argument('--frames', type=int, default=400)
    ap.add_argument('--binary', default=os.path.join(os.path.dirname(__file__), '..', 'build', 'suhmo'))
    ap.add_argument('--copy-to', help='copy the best snapshot (checkpoint.bin) into this run directory')
    a = ap.parse_args()
    if a.split == 'test':
        print('select_snapshot: refusing to select on the test split (it is for the final report)', file=sys.stderr)
        return 2
    snapdir = os.path.join(a.run, 'snapshots')
    if not os.path.isdir(snapdir):
        print(f'select_snapshot: {snapdir} does not exist (train with --keep-every N)', file=sys.stderr)
        return 2
    snaps = sorted(d for d in os.listdir(snapdir) if os.path.isfile(os.path.join(snapdir, d, 'checkpoint.bin')))
    if not snaps:
        print(f'select_snapshot: no snapshots in {snapdir}', file=sys.stderr)
        return 2
    files = motion_check.split_files(a.data, a.split)
    step = max(1, len(files) // a.refs)
    files = files[::step][:a.refs]
    print(f'{len(snaps)} snapshots, {len(files)} {a.split} references, {a.samples} samples x {a.frames} frames')
    print('| iteration | IOD min | IOD max | speed ratio | spread (IOD) | score |')
    print('|---|---|---|---|---|---|')
    best = None
    for s in snaps:
        m = motion_check.measure(os.path.join(snapdir, s), a.data, files, a.frames, a.samples, a.binary)
        sc = score(m)
        print(f"| {int(s)} | {m['iod_min']:.2f} | {m['iod_max']:.2f} | {m['speed_ratio']:.2f} | {m['spread']:.3f} | {sc:.2f} |", flush=True)
        if m['spread'] > 0.01 and (best is None or sc < best[0]):
            best = (sc, s)
    if best is None:
        print('select_snapshot: every snapshot gives identical samples', file=sys.stderr)
        return 1
    print(f'best: iteration {int(best[1])} (score {best[0]:.2f}; <= 1 meets the criteria on these references)')
    if a.copy_to:
        os.makedirs(a.copy_to, exist_ok=True)
        shutil.copyfile(os.path.join(snapdir, best[1], 'checkpoint.bin'), os.path.join(a.copy_to, 'checkpoint.bin.tmp'))
        os.replace(os.path.join(a.copy_to, 'checkpoint.bin.tmp'), os.path.join(a.copy_to, 'checkpoint.bin'))
        print(f'copied to {a.copy_to}/checkpoint.bin')
    return 0


if __name__ == '__main__':
    sys.exit(main())
