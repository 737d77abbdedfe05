#!/usr/bin/env python3
"""PyTorch twin of soe-models' RasterCnn and PlanTf at their default sizes, timed on the CPU.

Run by `cargo xtask bench --torch` (never by tests or CI). Mirrors
crates/soe-models/src/{raster_cnn,plantf,loss,optim,perf}.rs layer for layer: the same widths,
kernels, GroupNorm groups, heads, pre-norm encoder (GELU, d_ff = 4 d, no dropout), state-dropout
attention, PointNet polyline encoder, mode decoder and agent head; the same synthetic input
shapes and padding; the same losses (winner-takes-all smooth L1 + mode cross-entropy + masked
agent smooth L1), global-norm clipping and AdamW with weight decay on rank >= 2 parameters only.
Prints one JSON object: {"framework", "version", "threads", "params", "rows": [...]}, with rows
in perf.rs's layout (model, case, batch, median_ms, min_ms, samples_per_s).
"""

import argparse
import json
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

# Default sizes (TrainConfig::default_for): raster 96 px, 6 + 1 channels; PlanTf d 64, 2 layers,
# 4 heads, 6 modes, 80 steps; 16 agents + ego, 20 history steps x 9; 32 polylines x 20 points x 6.
RASTER = dict(in_channels=7, size=96, widths=(16, 32, 64, 96), head_hidden=256, future_steps=16)
PLANTF = dict(dim=64, layers=2, heads=4, modes=6, steps=80, agents=17, hist=20, agent_ch=9,
              agent_types=5, polylines=32, points=20, map_ch=6)
SYNTH_VALID = (9, 24, 16)  # perf.rs: valid agents (ego incl.), polylines, points per polyline
CLIP_NORM = 5.0
WEIGHT_DECAY = 1e-4
EPS = 1e-8


def groups(c):
    return next(g for g in range(8, 0, -1) if c % g == 0)


class ConvBn(nn.Module):
    def __init__(self, c_in, c_out, stride, k):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, k, stride=stride, padding=k // 2, bias=False)
        self.bn = nn.GroupNorm(groups(c_out), c_out)

    def forward(self, x):
        return self.bn(self.conv(x))


class ResBlock(nn.Module):
    def __init__(self, c_in, c_out, stride):
        super().__init__()
        self.a = ConvBn(c_in, c_out, stride, 3)
        self.b = ConvBn(c_out, c_out, 1, 3)
        self.shortcut = ConvBn(c_in, c_out, stride, 1) if stride != 1 or c_in != c_out else None

    def forward(self, x):
        y = self.b(F.relu(self.a(x)))
        s = x if self.shortcut is None else self.shortcut(x)
        return F.relu(y + s)


class RasterCnn(nn.Module):
    def __init__(self, in_channels, widths, head_hidden, future_steps, **_):
        super().__init__()
        w = widths
        self.stem = ConvBn(in_channels, w[0], 2, 3)
        self.blocks = nn.ModuleList([ResBlock(w[0], w[0], 1), ResBlock(w[0], w[1], 2),
                                     ResBlock(w[1], w[2], 2), ResBlock(w[2], w[3], 2)])
        self.fc1 = nn.Linear(w[3] + 2, head_hidden)
        self.fc2 = nn.Linear(head_hidden, future_steps * 3)
        self.steps = future_steps

    def forward(self, raster, ego):
        x = F.relu(self.stem(raster))
        for b in self.blocks:
            x = b(x)
        x = x.mean(dim=(2, 3))
        h = F.relu(self.fc1(torch.cat([x, ego], 1)))
        return self.fc2(h).reshape(x.shape[0], self.steps, 3)


class Head(nn.Module):
    """Linear, LayerNorm, ReLU, Linear."""

    def __init__(self, d_in, hidden, d_out):
        super().__init__()
        self.a = nn.Linear(d_in, hidden)
        self.norm = nn.LayerNorm(hidden)
        self.b = nn.Linear(hidden, d_out)

    def forward(self, x):
        return self.b(F.relu(self.norm(self.a(x))))


class Mlp(nn.Module):
    """Linear, ReLU, Linear (PlanTf's positional and speed-limit MLPs)."""

    def __init__(self, d_in, hidden, d_out):
        super().__init__()
        self.a = nn.Linear(d_in, hidden)
        self.b = nn.Linear(hidden, d_out)

    def forward(self, x):
        return self.b(F.relu(self.a(x)))


class PlanTf(nn.Module):
    def __init__(self, dim, layers, heads, modes, steps, hist, agent_ch, agent_types, map_ch, **_):
        super().__init__()
        d = dim
        self.d, self.modes, self.steps = d, modes, steps
        self.history = Head(hist * agent_ch, 2 * d, d)
        self.type_emb = nn.Embedding(agent_types, d)
        self.state_proj = nn.ModuleList([nn.Linear(1, d) for _ in range(6)])
        self.state_pos = nn.Embedding(6, d)
        self.state_query = nn.Embedding(1, d)
        self.state_attn = nn.MultiheadAttention(d, min(max(heads, 1), 4), dropout=0.0,
                                                batch_first=True)
        self.point_mlp = Head(map_ch, d, 2 * d)
        self.point_mlp2 = Head(4 * d, 2 * d, d)
        self.map_type = nn.Embedding(3, d)
        self.map_route = nn.Embedding(2, d)
        self.map_light = nn.Embedding(4, d)
        self.speed_mlp = Mlp(1, d, d)
        self.speed_unknown = nn.Embedding(1, d)
        self.pos_mlp = Mlp(4, d, d)
        layer = nn.TransformerEncoderLayer(d, heads, 4 * d, dropout=0.0, activation="gelu",
                                           batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d)
        self.mode_proj = nn.Linear(d, modes * d)
        self.loc_head = Head(d, 2 * d, steps * 4)
        self.pi_head = Head(d, 2 * d, 1)
        self.pred_head = Head(d, 2 * d, steps * 2)

    def forward(self, x):
        d = self.d
        b, a, t, c = x["agent_history"].shape
        agents = self.history(x["agent_history"].reshape(b, a, t * c)) + self.type_emb(
            x["agent_type"])
        es = x["ego_state"]
        state = torch.cat([self.state_proj[i](es[:, i:i + 1]).reshape(b, 1, d) for i in range(6)],
                          1)
        state = state + self.state_pos(torch.arange(6).reshape(1, 6).expand(b, 6))
        q = self.state_query(torch.zeros(b, 1, dtype=torch.long))
        ego, _ = self.state_attn(q, state, state, key_padding_mask=x["ego_state_hidden"],
                                 need_weights=False)
        agents = torch.cat([ego, agents[:, 1:]], 1)
        _, m, p, mc = x["map_points"].shape
        invalid = ~x["map_point_valid"].unsqueeze(-1)
        f1 = self.point_mlp(x["map_points"].reshape(b * m * p, mc)).reshape(b, m, p, 2 * d)
        f1 = f1.masked_fill(invalid, 0.0)
        # point_mlp2(cat(f1, max_p f1)) with its first linear split by weight columns, as in
        # plantf.rs's point_mlp2_of: per-point f1 @ W_top, per-polyline max @ W_bottom + bias.
        lin = self.point_mlp2.a
        pooled = f1.max(dim=2, keepdim=True).values
        h = F.linear(f1, lin.weight[:, :2 * d]) + F.linear(pooled, lin.weight[:, 2 * d:], lin.bias)
        f2 = self.point_mlp2.b(F.relu(self.point_mlp2.norm(h)))
        poly = f2.masked_fill(invalid, 0.0).max(dim=2).values
        has = x["map_has_speed"]
        speed = self.speed_mlp(x["map_speed"]) * has + self.speed_unknown(
            torch.zeros(b, m, dtype=torch.long)) * (1.0 - has)
        mp = (poly + self.map_type(x["map_type"]) + self.map_route(x["map_on_route"])
              + self.map_light(x["map_light"]) + speed)
        pos = self.pos_mlp(torch.cat([x["agent_pos"], x["map_pos"]], 1))
        tokens = torch.cat([agents, mp], 1) + pos
        pad = torch.cat([x["agent_pad"], x["map_pad"]], 1)
        enc = self.norm(self.encoder(tokens, src_key_padding_mask=pad))
        modes = self.mode_proj(enc[:, 0]).reshape(b, self.modes, d)
        traj = self.loc_head(modes).reshape(b, self.modes, self.steps, 4)
        logits = self.pi_head(modes).reshape(b, self.modes)
        preds = self.pred_head(enc[:, 1:a]).reshape(b, a - 1, self.steps, 2)
        return traj, logits, preds


def plantf_loss(traj, logits, preds, target, agent_target, agent_mask):
    b = traj.shape[0]
    dist = (traj[..., :2] - target[:, None, :, :2]).square().sum(3).sqrt().sum(2)
    best = dist.argmin(1)
    chosen = traj[torch.arange(b), best]
    reg = F.smooth_l1_loss(chosen, target)
    cls = F.cross_entropy(logits, best)
    n_obs = agent_mask.sum().clamp_min(1.0)
    ab = ((preds - agent_target) * agent_mask).abs()
    sl1 = ab.clamp_max(1.0).square() * 0.5 + (ab - 1.0).clamp_min(0.0)
    return reg + cls + sl1.sum() / (n_obs * 2.0)


def synthetic_plantf(b, hide, g):
    p = PLANTF
    a, m, pts = p["agents"], p["polylines"], p["points"]
    va, vm, vp = SYNTH_VALID
    u = lambda *s: torch.rand(*s, generator=g) * 2 - 1
    ri = lambda k, *s: torch.randint(0, k, s, generator=g)
    hidden = torch.zeros(b, 6, dtype=torch.bool)
    if hide:
        hidden[:, 3:] = torch.rand(b, 3, generator=g) < 0.75
    return {
        "agent_history": u(b, a, p["hist"], p["agent_ch"]),
        "agent_pad": (torch.arange(a) >= va).expand(b, a).contiguous(),
        "agent_type": ri(p["agent_types"], b, a),
        "agent_pos": u(b, a, 4),
        "ego_state": u(b, 6),
        "ego_state_hidden": hidden,
        "map_points": u(b, m, pts, p["map_ch"]),
        "map_point_valid": ((torch.arange(m)[:, None] < vm) & (torch.arange(pts)[None] < vp))
        .expand(b, m, pts).contiguous(),
        "map_pad": (torch.arange(m) >= vm).expand(b, m).contiguous(),
        "map_type": ri(3, b, m),
        "map_on_route": ri(2, b, m),
        "map_light": ri(4, b, m),
        "map_speed": u(b, m, 1),
        "map_has_speed": ri(2, b, m, 1).float(),
        "map_pos": u(b, m, 4),
    }


def optimizer(model):
    decay = [q for q in model.parameters() if q.ndim >= 2]
    rest = [q for q in model.parameters() if q.ndim < 2]
    return torch.optim.AdamW([{"params": decay, "weight_decay": WEIGHT_DECAY},
                              {"params": rest, "weight_decay": 0.0}], lr=1e-4, eps=EPS)


def timed(warmup, iters, f):
    for _ in range(warmup):
        f()
    t = []
    for _ in range(max(iters, 1)):
        t0 = time.perf_counter()
        f()
        t.append((time.perf_counter() - t0) * 1e3)
    t.sort()
    return t[len(t) // 2], t[0]


def row(model, case, batch, tm):
    med, mn = tm
    return dict(model=model, case=case, batch=batch, median_ms=med, min_ms=mn,
                samples_per_s=batch / max(med / 1e3, 1e-12))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--iters-b1", type=int, default=40)
    ap.add_argument("--iters-b64", type=int, default=8)
    ap.add_argument("--iters-train", type=int, default=8)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_num_interop_threads(1)
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(7)
    rows, params = [], {}
    iters = lambda b: args.iters_b1 if b == 1 else args.iters_b64

    cnn = RasterCnn(**RASTER).eval()
    params["raster"] = sum(q.numel() for q in cnn.parameters())
    c, s = RASTER["in_channels"], RASTER["size"]
    for b in (1, 64):
        x, e = torch.rand(b, c, s, s, generator=g) * 2 - 1, torch.rand(b, 2, generator=g)
        with torch.inference_mode():
            rows.append(row("raster", "infer", b, timed(args.warmup, iters(b), lambda: cnn(x, e))))
    cnn = RasterCnn(**RASTER).train()
    opt = optimizer(cnn)
    x, e = torch.rand(32, c, s, s, generator=g) * 2 - 1, torch.rand(32, 2, generator=g)
    y = torch.rand(32, RASTER["future_steps"], 3, generator=g) * 2 - 1

    def cnn_step():
        opt.zero_grad(set_to_none=True)
        F.smooth_l1_loss(cnn(x, e), y).backward()
        torch.nn.utils.clip_grad_norm_(cnn.parameters(), CLIP_NORM)
        opt.step()

    rows.append(row("raster", "train", 32, timed(min(args.warmup, 2), args.iters_train, cnn_step)))

    tf = PlanTf(**PLANTF).eval()
    params["plantf"] = sum(q.numel() for q in tf.parameters())
    for b in (1, 64):
        x = synthetic_plantf(b, False, g)
        with torch.inference_mode():
            rows.append(row("plantf", "infer", b, timed(args.warmup, iters(b), lambda: tf(x))))
    tf = PlanTf(**PLANTF).train()
    opt = optimizer(tf)
    x = synthetic_plantf(32, True, g)
    n, steps = PLANTF["agents"] - 1, PLANTF["steps"]
    y = torch.rand(32, steps, 4, generator=g) * 2 - 1
    at = torch.rand(32, n, steps, 2, generator=g) * 2 - 1
    am = (torch.rand(32, n, steps, 1, generator=g) < 0.5).float()

    def tf_step():
        opt.zero_grad(set_to_none=True)
        plantf_loss(*tf(x), y, at, am).backward()
        torch.nn.utils.clip_grad_norm_(tf.parameters(), CLIP_NORM)
        opt.step()

    rows.append(row("plantf", "train", 32, timed(min(args.warmup, 2), args.iters_train, tf_step)))
    print(json.dumps(dict(framework="pytorch", version=torch.__version__, threads=args.threads,
                          params=params, rows=rows)))


if __name__ == "__main__":
    main()
