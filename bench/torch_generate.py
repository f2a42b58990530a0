#!/usr/bin/python3
"""Generation throughput of the PyTorch peer's generator (Generator.forward under no_grad, the
Python loop over LSTMCell) for 1 face (a pair: batch 2) and 64 faces (batch 128), and its cost per
frame as the sequence grows (T = 100 vs 1000).
usage: torch_generate.py PEER_DIR [--H 256] [--threads 2] [--json OUT]
"""
import argparse
import json
import sys
import time

import torch

ap = argparse.ArgumentParser()
ap.add_argument('peer_dir')
ap.add_argument('--H', type=int, default=256)
ap.add_argument('--threads', type=int, default=2)
ap.add_argument('--json', default=None)
a = ap.parse_args()
sys.path.insert(0, a.peer_dir)
import torch_suhmo_step as peer  # noqa: E402

torch.set_num_threads(a.threads)
torch.manual_seed(0)
G = peer.Generator(a.H).eval()
recs = []
for faces in (1, 64):
    B = 2 * faces
    p0 = torch.rand(B, peer.D)
    v0 = torch.zeros(B, peer.D)
    z = 0.1 * torch.randn(B, a.H)
    with torch.no_grad():
        G(p0, v0, z, 20)  # warm-up
        per = {}
        for T in (100, 1000):
            t0 = time.perf_counter()
            G(p0, v0, z, T)
            per[T] = (time.perf_counter() - t0) / T
    rec = dict(mode='generate', model='torch-peer', H=a.H, faces=faces, threads=a.threads,
               us_per_step_T100=1e6 * per[100], us_per_step_T1000=1e6 * per[1000],
               face_frames_per_s=faces / per[1000], T1000_over_T100=per[1000] / per[100])
    print(json.dumps(rec))
    recs.append(rec)
if a.json:
    with open(a.json, 'a') as f:
        for r in recs:
            f.write(json.dumps(r) + '\n')
