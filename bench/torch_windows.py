#!/usr/bin/python3
"""Prints the windows ('start tau' per line) the PyTorch peer draws, in draw order, so that
`suhmo bench --windows FILE` times exactly the same windows (the peer's cost varies +-30% with tau).

The peer (../shared/bench/torch_suhmo_step.py, GAN.__init__/random_window) draws from
torch.Generator().manual_seed(seed + 1): per iteration two windows in d_step (Dj, Dm) and two in
g_step, each as tau = randint(5, T+1), start = randint(0, T-tau+1).
usage: torch_windows.py ITERATIONS [--T 40] [--seed 0]
"""
import argparse

import torch

ap = argparse.ArgumentParser()
ap.add_argument('iterations', type=int)
ap.add_argument('--T', type=int, default=40)
ap.add_argument('--seed', type=int, default=0)
a = ap.parse_args()
gen = torch.Generator().manual_seed(a.seed + 1)
for _ in range(4 * a.iterations):
    tau = int(torch.randint(5, a.T + 1, (1,), generator=gen))
    start = int(torch.randint(0, a.T - tau + 1, (1,), generator=gen))
    print(start, tau)
