#!/usr/bin/env python3
"""Writes the small seed corpus in fuzz/corpus/<target>/ (standard library only, no numpy).

The seeds are valid files (so the fuzzer starts from deep inside the parsers) plus a few
near-misses of each validation rule. Deterministic: running it again gives the same bytes.
"""
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def out(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


# ---------------------------------------------------------------------------------------------
# .npy
# ---------------------------------------------------------------------------------------------
def npy(descr, shape, payload, fortran=False, major=1, pad=True):
    dims = "".join(f"{d}, " for d in shape).rstrip(" ")
    if len(shape) > 1:
        dims = dims.rstrip(",")
    d = "{'descr': '%s', 'fortran_order': %s, 'shape': (%s), }" % (descr, "True" if fortran else "False", dims)
    lb = 2 if major == 1 else 4
    prefix = 6 + 2 + lb
    total = (prefix + len(d) + 1 + 63) // 64 * 64 if pad else prefix + len(d) + 1
    d = d + " " * (total - prefix - len(d) - 1) + "\n"
    head = b"\x93NUMPY" + bytes([major, 0]) + len(d).to_bytes(lb, "little")
    return head + d.encode() + payload


def floats(fmt, values):
    return struct.pack("<%d%s" % (len(values), fmt), *values)


pose = [float(100 + (i * 37) % 50) for i in range(136)]
out("npy", "pose_f4.seed", npy("<f4", (68, 2), floats("f", pose)))
out("npy", "track_f8.seed", npy("<f8", (2, 136), floats("d", pose * 2)))
out("npy", "track3_f4.seed", npy("<f4", (1, 68, 2), floats("f", pose)))
out("npy", "scalar_f8.seed", npy("<f8", (), floats("d", [1.5])))
out("npy", "empty_f4.seed", npy("<f4", (0,), b""))
out("npy", "v2_f4.seed", npy("<f4", (3,), floats("f", [1, 2, 3]), major=2))
out("npy", "v3_f8.seed", npy("<f8", (2,), floats("d", [1, 2]), major=3, pad=False))
out("npy", "bigendian.seed", npy(">f4", (2,), b"\0" * 8))
out("npy", "fortran.seed", npy("<f4", (2, 2), b"\0" * 16, fortran=True))
out("npy", "int.seed", npy("<i4", (2,), b"\0" * 8))
out("npy", "truncated.seed", npy("<f4", (4,), b"\0" * 9))
out("npy", "nan.seed", npy("<f4", (2,), floats("f", [float("nan"), float("inf")])))
out("npy", "huge.seed", npy("<f8", (4294967296, 4294967296), b""))

# ---------------------------------------------------------------------------------------------
# manifest.csv
# ---------------------------------------------------------------------------------------------
out("manifest", "basic.csv", "file,identity,fps,split,width,height\nclip_0.npy,id0,25,train,512,512\nclip_1.npy,id1,25,test,,\n")
out("manifest", "quoted.csv", 'file,identity,fps,split,note\r\n"a,b.npy","x ""y""",30,train,"two\nlines"\r\n')
out("manifest", "minimal.csv", "file\nonly.npy")
out("manifest", "extra.csv", "identity,file,source,fps\np,t/1.npy,cam,29.97\np,t/../t/2.npy,,1e1\n\n")
out("manifest", "bad_number.csv", "file,fps\na.npy,abc\nb.npy,-3\n")
out("manifest", "no_file.csv", "identity,fps\nx,25\n")
out("manifest", "ragged.csv", "file,split\na.npy\nb.npy,train,extra\n")
out("manifest", "stray_quote.csv", 'file\na"b.npy\n"c.npy"x\n"unterminated\n')

# ---------------------------------------------------------------------------------------------
# checkpoints (first byte: 0 = whole file as is, 1 = body only, wrapped by the target)
# ---------------------------------------------------------------------------------------------
MODEL = ("variant=rnn\nhidden=16\nembed=16\nembed_d=16\npred_len=8\nmax_observed=2\nlearned_init=1\npair_g=1\n"
         "joint_d=1\ndelta=0\nadversarial=1\nspectral_norm_d=1\nspectral_norm_g=0\npositional_encoding_d=0\n"
         "windows=random\nwindows_per_step=2\nmin_window=5\n")
TRAIN = ("batch=4\niters=10\nlr_g=0.0002\nlr_d=0.0001\nbeta1=0.5\nbeta2=0.999\nlr_step=0\nlr_gamma=0.1\nclip=1\n"
         "lambda_l2=0.01\nlambda_rec=0\nsame_track_pairs=0\naugment=1\ncentre_frames=0\nsmoothing=2\nseed=1\n")


def s(text):
    b = text.encode() if isinstance(text, str) else text
    return struct.pack("<Q", len(b)) + b


def param(name, rows, cols, dtype, adam):
    n = rows * cols
    fmt = "f" if dtype == 1 else "d"
    vals = floats(fmt, [0.25 * i for i in range(n)])
    b = s(name) + struct.pack("<qqB", rows, cols, dtype) + vals
    if adam:
        b += floats(fmt, [0.0] * n) + floats(fmt, [0.5] * n)
    return b


def store(name, params, adam, step, dtype):
    b = s(name) + struct.pack("<Bq", 1 if adam else 0, step) + struct.pack("<I", len(params))
    for p in params:
        b += param(*p, dtype, adam)
    return b


def body(kind, config, stores, extra):
    b = s(kind) + s(config) + struct.pack("<I", len(stores)) + b"".join(stores)
    b += struct.pack("<I", len(extra)) + b"".join(s(k) + s(v) for k, v in sorted(extra.items()))
    return b


def wrap(b, version=1):
    head = b"SUHMOCKP" + struct.pack("<IIQ", version, 0, len(b))
    return head + b + struct.pack("<I", zlib.crc32(head + b) & 0xFFFFFFFF)


g = store("generator", [("w", 2, 3), ("b", 1, 3)], True, 7, 1)
d = store("discriminators", [("d.w", 3, 1)], False, 0, 2)
extra = {"train_config": TRAIN, "iteration": "10", "rng": "1 2 3", "data_rng": "4 5 6"}
full = body("suhmo-gan", MODEL, [g, d], extra)
out("checkpoint", "raw_valid.bin", b"\0" + wrap(full))
out("checkpoint", "raw_version2.bin", b"\0" + wrap(full, version=2))
out("checkpoint", "raw_truncated.bin", b"\0" + wrap(full)[:-9])
out("checkpoint", "body_valid.bin", b"\1" + full)
out("checkpoint", "body_f64_only.bin", b"\1" + body("suhmo-gan", MODEL.replace("rnn", "transformer"), [d], {"train_config": TRAIN}))
out("checkpoint", "body_other_kind.bin", b"\1" + body("other-model", "x=1\n", [], {}))
out("checkpoint", "body_empty.bin", b"\1" + body("", "", [], {}))
# Regression seed (finding 1 of the first fuzz run): an integer key of the train config far
# outside int's range made TrainConfig::parse's static_cast undefined behaviour.
out("checkpoint", "body_train_config_overflow.bin",
    b"\1" + body("suhmo-gan", MODEL, [], {"train_config": TRAIN.replace("batch=4", "batch=1e300")}))
