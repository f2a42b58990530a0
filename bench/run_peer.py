#!/usr/bin/python3
"""Runs the PyTorch peer's `step` mode for one (H, B) cell as a child process and adds its peak RSS
(getrusage of the child) to the JSON record it writes.
usage: run_peer.py PEER_SCRIPT H B WARMUP ITERS THREADS OUT.jsonl
"""
import json
import resource
import subprocess
import sys
import tempfile

peer, H, B, warmup, iters, threads, out = sys.argv[1:8]
with tempfile.NamedTemporaryFile(suffix='.jsonl') as tmp:
    subprocess.run(['/usr/bin/python3', peer, 'step', '--H', H, '--B', B, '--warmup', warmup, '--iters', iters,
                    '--threads', threads, '--slow-s', '1e9', '--json', tmp.name], check=True, stdout=subprocess.DEVNULL)
    rec = json.loads(open(tmp.name).read().strip().splitlines()[-1])
rec['peak_rss_mb'] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
with open(out, 'a') as f:
    f.write(json.dumps(rec) + '\n')
