#!/usr/bin/python3
"""Writes the PyTorch reference fixtures tests/golden/*.bin for tests/test_torch_parity.cpp.

The llm.c validation pattern (engine-design.md sections 4 and 5.6): build each small module in
PyTorch, in float64, from torch.manual_seed(42); run one forward and one backward of
loss = sum(out * R) with a random R (a random vector-Jacobian product, which hides no symmetric
bug the way an all-ones upstream gradient can); dump inputs, parameters, outputs, R, loss and every
parameter and input gradient. The C++ test loads the parameters by name into the engine's
modules and must reproduce everything at rtol 1e-9 / atol 1e-10.

Run with Debian's interpreter, which has python3-torch (pyenv's python3 has no dist-packages):
    /usr/bin/python3 scripts/make_golden.py

File format (little-endian), one file per fixture:
    header  8 bytes magic b"SUHMOGLD" | u32 version | u32 record count
    record  u32 name length | name (UTF-8) | u32 rows | u32 cols | rows*cols float64 (C order)
Every tensor is written as a matrix: 0-d as (1,1), 1-d as (1,n), (B,T,C) as (B*T, C) with row
b*T + t (batch-major, the engine's sequence layout), (1,B,H) LSTM states as (B,H).
Bump VERSION whenever the contents or the layout of any fixture change.
"""

import os
import struct
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F

MAGIC = b"SUHMOGLD"
VERSION = 1
OUT_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "golden")


def as_matrix(t):
    # clone(): .to()/.contiguous() return the tensor itself when nothing changes, and a record
    # must not alias a parameter that a later optimiser step updates in place.
    t = t.detach().to(torch.float64).clone().contiguous()
    if t.dim() == 0:
        return t.reshape(1, 1)
    if t.dim() == 1:
        return t.reshape(1, -1)
    return t.reshape(-1, t.shape[-1])


class Fixture:
    """Named records, written in insertion order."""

    def __init__(self, name):
        self.name = name
        self.records = []

    def add(self, name, tensor):
        assert all(n != name for n, _ in self.records), f"{self.name}: duplicate record {name}"
        self.records.append((name, as_matrix(tensor)))

    def add_grads(self, named_tensors):
        """grad.<name> for every tensor that takes part in the backward pass."""
        for name, t in named_tensors:
            assert t.grad is not None, f"{self.name}: {name} has no gradient"
            self.add("grad." + name, t.grad)

    def write(self):
        os.makedirs(OUT_DIR, exist_ok=True)
        path = os.path.join(OUT_DIR, self.name + ".bin")
        with open(path, "wb") as f:
            f.write(MAGIC)
            f.write(struct.pack("<II", VERSION, len(self.records)))
            for name, m in self.records:
                raw = name.encode("utf-8")
                f.write(struct.pack("<I", len(raw)))
                f.write(raw)
                f.write(struct.pack("<II", m.shape[0], m.shape[1]))
                f.write(m.numpy().astype("<f8").tobytes(order="C"))
        print(f"wrote {os.path.relpath(path)} ({len(self.records)} records, {os.path.getsize(path)} bytes)")


def leaf(t):
    return t.detach().clone().requires_grad_(True)


def vjp_loss(fx, out, tag="R"):
    """loss = sum(out * R) for a random R, recorded as `tag`."""
    r = torch.randn_like(out)
    fx.add(tag, r)
    return (out * r).sum()


def add_params(fx, module, prefix=""):
    for name, p in module.named_parameters():
        fx.add(prefix + name, p)


def param_grads(fx, module, prefix=""):
    for name, p in module.named_parameters():
        fx.add("grad." + prefix + name, p.grad)


def randomise_(module, std=0.1):
    """Biases and norm gains default to 0/1 in PyTorch, which would leave their gradients untested."""
    with torch.no_grad():
        for name, p in module.named_parameters():
            if name.endswith("bias") or "norm" in name or name.startswith("ln."):
                p.add_(std * torch.randn_like(p))


# -------------------------------------------------------------------------------------------
# Fixtures. Each one starts from manual_seed(42), so adding a fixture never changes the others.
# -------------------------------------------------------------------------------------------


def linear():
    torch.manual_seed(42)
    fx = Fixture("linear")
    lin = nn.Linear(4, 5)
    randomise_(lin)
    x = leaf(torch.randn(3, 4))
    out = lin(x)
    add_params(fx, lin)
    fx.add("x", x)
    fx.add("out", out)
    loss = vjp_loss(fx, out)
    loss.backward()
    fx.add("loss", loss)
    param_grads(fx, lin)
    fx.add_grads([("x", x)])
    fx.write()


def mlp():
    """Linear(4,8) -> LayerNorm(8) -> LeakyReLU(0.01) -> Linear(8,3), batch 5."""
    torch.manual_seed(42)
    fx = Fixture("mlp")
    net = nn.ModuleDict({"fc1": nn.Linear(4, 8), "ln": nn.LayerNorm(8), "fc2": nn.Linear(8, 3)})
    with torch.no_grad():
        net["ln"].weight.add_(0.1 * torch.randn(8))
        net["ln"].bias.add_(0.1 * torch.randn(8))
    x = leaf(torch.randn(5, 4))
    h = net["fc1"](x)
    fx.add("hidden.fc1", h)
    h = net["ln"](h)
    fx.add("hidden.ln", h)
    out = net["fc2"](F.leaky_relu(h, 0.01))
    add_params(fx, net)
    fx.add("x", x)
    fx.add("out", out)
    loss = vjp_loss(fx, out)
    loss.backward()
    fx.add("loss", loss)
    param_grads(fx, net)
    fx.add_grads([("x", x)])
    fx.write()


def lstm():
    """nn.LSTM(4, 5), batch 3, 5 steps, random h0/c0; loss = sum(out*R) + sum(c_n*Rc)."""
    torch.manual_seed(42)
    fx = Fixture("lstm")
    B, T, I, H = 3, 5, 4, 5
    net = nn.LSTM(I, H, batch_first=True)
    x = leaf(torch.randn(B, T, I))
    h0 = leaf(torch.randn(1, B, H))
    c0 = leaf(torch.randn(1, B, H))
    out, (hn, cn) = net(x, (h0, c0))
    # Gate order i, f, g, o in the rows of weight_ih (4H, I), weight_hh (4H, H), b_ih, b_hh.
    for name, p in net.named_parameters():
        fx.add(name.replace("_l0", ""), p)
    fx.add("x", x)
    fx.add("h0", h0)
    fx.add("c0", c0)
    fx.add("out", out)
    fx.add("h_n", hn)
    fx.add("c_n", cn)
    loss = vjp_loss(fx, out) + vjp_loss(fx, cn, "Rc")  # c_n's own path reaches the loss too
    loss.backward()
    fx.add("loss", loss)
    for name, p in net.named_parameters():
        fx.add("grad." + name.replace("_l0", ""), p.grad)
    fx.add_grads([("x", x), ("h0", h0), ("c0", c0)])
    fx.write()


def causal_mask(T):
    return torch.triu(torch.ones(T, T, dtype=torch.bool), diagonal=1)  # True = not attended


def attention(name, cross):
    """nn.MultiheadAttention(d, 1, batch_first=True), causal. With `cross`, keys and values come
    from the pair-swapped batch (row 2k <-> 2k+1), SUHMo's batch-cross attention."""
    torch.manual_seed(42)
    fx = Fixture(name)
    B, T, d = (4, 4, 6) if cross else (2, 4, 6)
    mha = nn.MultiheadAttention(d, 1, batch_first=True)
    randomise_(mha)
    x = leaf(torch.randn(B, T, d))
    kv = x[torch.tensor([b ^ 1 for b in range(B)])] if cross else x
    out, _ = mha(x, kv, kv, attn_mask=causal_mask(T), need_weights=False)
    add_params(fx, mha)
    fx.add("x", x)
    fx.add("out", out)
    loss = vjp_loss(fx, out)
    loss.backward()
    fx.add("loss", loss)
    param_grads(fx, mha)
    fx.add_grads([("x", x)])
    fx.write()


def hinge():
    """L_D = mean relu(1 - real) + mean relu(1 + fake), L_G = -mean fake (scores (6,1))."""
    torch.manual_seed(42)
    fx = Fixture("hinge")

    def away_from_kinks(t):
        # |s -+ 1| >= 0.1 so the relu kinks are never on an element (the gradient jumps there).
        for kink in (1.0, -1.0):
            near = (t - kink).abs() < 0.1
            t = torch.where(near, t + 0.3, t)
        return t

    real = leaf(away_from_kinks(1.5 * torch.randn(6, 1)))
    fake = leaf(away_from_kinks(1.5 * torch.randn(6, 1)))
    loss_d = F.relu(1 - real).mean() + F.relu(1 + fake).mean()
    gd_real, gd_fake = torch.autograd.grad(loss_d, [real, fake])
    loss_g = -fake.mean()
    (gg_fake,) = torch.autograd.grad(loss_g, [fake])
    fx.add("real", real)
    fx.add("fake", fake)
    fx.add("loss_d", loss_d)
    fx.add("loss_g", loss_g)
    fx.add("grad_d.real", gd_real)
    fx.add("grad_d.fake", gd_fake)
    fx.add("grad_g.fake", gg_fake)
    fx.write()


def adam_lstm():
    """5 Adam steps (lr 1e-2, betas (0.5, 0.999)) of LSTM(3,4) + Linear(4,2) under MSE, batch 2,
    3 steps, zero initial state. losses[k] is the loss before update k; final.* the parameters
    after the 5th update; grad.* the gradients of the first step."""
    torch.manual_seed(42)
    fx = Fixture("adam_lstm")
    B, T, I, H, O = 2, 3, 3, 4, 2
    lstm_ = nn.LSTM(I, H, batch_first=True)
    head = nn.Linear(H, O)
    x = torch.randn(B, T, I)
    y = torch.randn(B, T, O)
    named = [("lstm." + n.replace("_l0", ""), p) for n, p in lstm_.named_parameters()]
    named += [("head." + n, p) for n, p in head.named_parameters()]
    for n, p in named:
        fx.add(n, p)
    fx.add("x", x)
    fx.add("y", y)
    opt = torch.optim.Adam([p for _, p in named], lr=1e-2, betas=(0.5, 0.999))
    losses = []
    for step in range(5):
        opt.zero_grad()
        out, _ = lstm_(x)
        loss = F.mse_loss(head(out), y)
        loss.backward()
        if step == 0:
            for n, p in named:
                fx.add("grad." + n, p.grad)
        losses.append(loss.item())
        opt.step()
    fx.add("losses", torch.tensor(losses))
    for n, p in named:
        fx.add("final." + n, p)
    fx.write()


def transformer_layer(name, decoder, causal):
    """One post-norm Transformer layer, nhead 1, ReLU, dropout 0, batch_first: nn.TransformerEncoderLayer
    (self-attention, causal or not) or nn.TransformerDecoderLayer (non-causal self-attention, then
    cross-attention to a memory of M = 3 tokens per sequence, as ACTOR's decoder). Batch 2, T 5, d 6,
    feed-forward 8."""
    torch.manual_seed(42)
    fx = Fixture(name)
    B, T, M, d, ff = 2, 5, 3, 6, 8
    kind = nn.TransformerDecoderLayer if decoder else nn.TransformerEncoderLayer
    layer = kind(d, 1, dim_feedforward=ff, dropout=0.0, activation="relu", batch_first=True, norm_first=False)
    layer.train()  # dropout is 0; training mode keeps PyTorch off its inference fast path
    randomise_(layer)
    x = leaf(torch.randn(B, T, d))
    mask = causal_mask(T) if causal else None
    if decoder:
        memory = leaf(torch.randn(B, M, d))
        out = layer(x, memory, tgt_mask=mask)
    else:
        out = layer(x, src_mask=mask)
    add_params(fx, layer)
    fx.add("x", x)
    if decoder:
        fx.add("memory", memory)
    fx.add("out", out)
    loss = vjp_loss(fx, out)
    loss.backward()
    fx.add("loss", loss)
    param_grads(fx, layer)
    fx.add_grads([("x", x)] + ([("memory", memory)] if decoder else []))
    fx.write()


def variational():
    """The Gaussian ops of the variational models, each with its own loss, on (3, 4) inputs:
    sample: z = mu + exp(logvar / 2) * eps, loss sum(z * R);
    kl_std: KL(N(mu, e^logvar) || N(0, 1)) summed over columns, averaged over rows, times a random R;
    kl_diag: KL(N(mu_q, e^lq) || N(mu_p, e^lp)), the same reduction, times a random R.
    The KLs are torch.distributions.kl_divergence, not the closed form the engine implements."""
    from torch.distributions import Normal, kl_divergence

    torch.manual_seed(42)
    fx = Fixture("variational")
    R_, C_ = 3, 4
    mu, logvar, eps = torch.randn(R_, C_), 0.7 * torch.randn(R_, C_), torch.randn(R_, C_)
    mu_p, logvar_p = torch.randn(R_, C_), 0.7 * torch.randn(R_, C_)
    for n, t in (("mu", mu), ("logvar", logvar), ("eps", eps), ("mu_p", mu_p), ("logvar_p", logvar_p)):
        fx.add(n, t)

    def normal(m, lv):
        return Normal(m, torch.exp(0.5 * lv))

    def one(tag, fn, names):
        inputs = [leaf(t) for t in names.values()]
        out = fn(*inputs)
        fx.add(tag + ".out", out)
        loss = vjp_loss(fx, out, tag + ".R")
        fx.add(tag + ".loss", loss)
        for n, g in zip(names, torch.autograd.grad(loss, inputs)):
            fx.add(f"{tag}.grad.{n}", g)

    one("sample", lambda m, lv, e: m + torch.exp(0.5 * lv) * e, {"mu": mu, "logvar": logvar, "eps": eps})
    std = Normal(torch.zeros(R_, C_), torch.ones(R_, C_))
    one("kl_std", lambda m, lv: kl_divergence(normal(m, lv), std).sum(-1).mean(), {"mu": mu, "logvar": logvar})
    one("kl_diag", lambda mq, lq, mp, lp: kl_divergence(normal(mq, lq), normal(mp, lp)).sum(-1).mean(),
        {"mu": mu, "logvar": logvar, "mu_p": mu_p, "logvar_p": logvar_p})
    fx.write()


def main():
    torch.set_default_dtype(torch.float64)
    print(f"torch {torch.__version__}, python {sys.version.split()[0]}")
    linear()
    mlp()
    lstm()
    attention("attention_causal", cross=False)
    attention("attention_cross", cross=True)
    hinge()
    adam_lstm()
    transformer_layer("transformer_encoder", decoder=False, causal=False)
    transformer_layer("transformer_encoder_causal", decoder=False, causal=True)
    transformer_layer("transformer_decoder", decoder=True, causal=False)
    variational()


if __name__ == "__main__":
    main()
