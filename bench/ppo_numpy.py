"""`tp2p train`'s frames per second against a NumPy PPO with the same defaults on the Python
Minigrid warehouse, measured side by side in one run (issue 22's target: >= 25x).

Usage (from the repository root; the venv of the Minigrid cross-check):

    python3 -m venv .venv-minigrid
    .venv-minigrid/bin/pip install -r host/warehouse/tests/minigrid/requirements.txt
    cargo build --release -p tp2p-cli
    .venv-minigrid/bin/python bench/ppo_numpy.py [--frames N] [--numpy-frames M] [--pairs P]

Each pair runs the NumPy PPO for `--numpy-frames` frames (default 102,400: 200 updates; its rate
is steady after the first few) and then `target/release/tp2p train --json --frames N` (default
1,000,000, the command's default), so both see about the same load; the ratio is per pair. The
tp2p figure is the report's `frames_per_s` (training only, evaluation excluded); the NumPy figure
is timed the same way (environment steps, the product, forward passes and updates).

The NumPy side is a straightforward PPO, the way torch-ac's is written, with `tp2p train`'s
defaults (host/learn/src/ppo.rs, nn.rs): 4 environments stepped in turn x 128 frames per update,
4 epochs of minibatches of 256, gamma 0.99, GAE lambda 0.95, clip 0.2 (ratio and value), entropy
0.01, value 0.5, gradient norm 0.5, Adam lr 1e-3 eps 1e-8, no advantage normalisation, time-outs
bootstrapped; one 64-64 tanh trunk with a joint head (6 logits + value), unit-norm columns,
float32. The environment is warehouse_minigrid.py's WarehouseEnv (real Minigrid 3.2.0) with
its StageAugmentWrapper as the product: the observation is the 7x7x3 codes / 10, the heading
one-hot and the automaton state one-hot (the ground-truth stage stands in for the WFA monitor,
as in that wrapper), paid Def. 4.7's +r_p / -r_c with `tp2p train`'s r_p = 1, r_c = 0.1; a new
layout every episode.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

# One thread, as `tp2p train` (a BLAS thread pool on 2 shared cores only adds contention).
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "host", "warehouse", "tests", "minigrid"))
from warehouse_minigrid import StageAugmentWrapper, WarehouseEnv  # noqa: E402

ENVS, T, EPOCHS, BATCH = 4, 128, 4, 256
GAMMA, LAM, CLIP, ENT, VAL, MAX_NORM, LR, EPS = 0.99, 0.95, 0.2, 0.01, 0.5, 0.5, 1e-3, 1e-8
HIDDEN, STAGES = 64, 7


def obs_vec(o: dict) -> np.ndarray:
    x = np.zeros(147 + 4 + STAGES, dtype=np.float32)
    x[:147] = o["image"].reshape(-1) / 10.0
    x[147 + o["direction"]] = 1.0
    x[151 + o["automaton"]] = 1.0
    return x


class Net:
    """d -> 64 -> 64 -> actions + 1, tanh, parameters in a list (Adam state beside them)."""

    def __init__(self, d: int, outs: int, rng: np.random.Generator):
        def layer(i, o):
            w = rng.standard_normal((i, o)).astype(np.float32)
            return w / np.linalg.norm(w, axis=0, keepdims=True), np.zeros(o, np.float32)

        (w1, b1), (w2, b2), (w3, b3) = layer(d, HIDDEN), layer(HIDDEN, HIDDEN), layer(HIDDEN, outs)
        self.p = [w1, b1, w2, b2, w3, b3]
        self.m = [np.zeros_like(x) for x in self.p]
        self.v = [np.zeros_like(x) for x in self.p]
        self.t = 0

    def forward(self, x):
        w1, b1, w2, b2, w3, b3 = self.p
        h1 = np.tanh(x @ w1 + b1)
        h2 = np.tanh(h1 @ w2 + b2)
        return h1, h2, h2 @ w3 + b3

    def backward(self, x, h1, h2, d_out):
        _, _, w2, _, w3, _ = self.p
        dh2 = (d_out @ w3.T) * (1 - h2 * h2)
        dh1 = (dh2 @ w2.T) * (1 - h1 * h1)
        return [x.T @ dh1, dh1.sum(0), h1.T @ dh2, dh2.sum(0), h2.T @ d_out, d_out.sum(0)]

    def adam(self, g):
        norm = np.sqrt(sum(float((x * x).sum()) for x in g))
        coef = MAX_NORM / (norm + 1e-6)
        if coef < 1:
            g = [x * coef for x in g]
        self.t += 1
        c1, c2 = 1 - 0.9**self.t, 1 - 0.999**self.t
        for p, gi, m, v in zip(self.p, g, self.m, self.v):
            m *= 0.9
            m += 0.1 * gi
            v *= 0.999
            v += 0.001 * gi * gi
            p -= (LR / c1) * m / (np.sqrt(v) / np.sqrt(c2) + EPS)


def log_softmax(z):
    z = z - z.max(axis=-1, keepdims=True)
    return z - np.log(np.exp(z).sum(axis=-1, keepdims=True))


def loss_grad(net, x, a, old_logp, old_v, adv, ret):
    h1, h2, out = net.forward(x)
    logits, v = out[:, :-1], out[:, -1]
    logp_all = log_softmax(logits)
    p = np.exp(logp_all)
    entropy = -(p * logp_all).sum(1)
    rows = np.arange(len(a))
    ratio = np.exp(logp_all[rows, a] - old_logp)
    surr1, surr2 = ratio * adv, np.clip(ratio, 1 - CLIP, 1 + CLIP) * adv
    g_logp = np.where(surr1 <= surr2, -ratio * adv, 0.0)
    onehot = np.zeros_like(p)
    onehot[rows, a] = 1
    inv_b = 1.0 / len(a)
    d_out = np.empty_like(out)
    d_out[:, :-1] = inv_b * (g_logp[:, None] * (onehot - p) + ENT * p * (logp_all + entropy[:, None]))
    v_clip = old_v + np.clip(v - old_v, -CLIP, CLIP)
    l1, l2 = (v - ret) ** 2, (v_clip - ret) ** 2
    g_v = np.where(l1 >= l2, 2 * (v - ret), np.where(np.abs(v - old_v) < CLIP, 2 * (v_clip - ret), 0.0))
    d_out[:, -1] = inv_b * VAL * g_v
    return net.backward(x, h1, h2, d_out.astype(np.float32))


def numpy_ppo(frames: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    envs = [StageAugmentWrapper(WarehouseEnv(), r_p=1.0, r_c=0.1) for _ in range(ENVS)]
    obs = np.stack([obs_vec(e.reset(seed=int(rng.integers(1 << 20, 1 << 32)))[0]) for e in envs])
    d = obs.shape[1]
    net = Net(d, 7, rng)
    n_up = max(1, frames // (ENVS * T))
    t0 = time.perf_counter()
    for _ in range(n_up):
        b_obs = np.empty((T, ENVS, d), np.float32)
        b_act = np.empty((T, ENVS), np.int64)
        b_logp, b_val, b_rew, b_mask = (np.empty((T, ENVS), np.float32) for _ in range(4))
        for t in range(T):
            b_obs[t] = obs
            _, _, out = net.forward(obs)
            logp_all = log_softmax(out[:, :-1])
            u = rng.random(ENVS)
            act = np.minimum((np.exp(logp_all).cumsum(1) < u[:, None]).sum(1), 5)
            b_act[t], b_logp[t], b_val[t] = act, logp_all[np.arange(ENVS), act], out[:, -1]
            for i, e in enumerate(envs):
                o, r, term, trunc, _ = e.step(int(act[i]))
                x = obs_vec(o)
                if trunc and not term:  # bootstrap a time-out with V(final observation)
                    r += GAMMA * float(net.forward(x[None])[2][0, -1])
                if term or trunc:
                    o, _ = e.reset(seed=int(rng.integers(1 << 20, 1 << 32)))
                    x = obs_vec(o)
                b_rew[t, i], b_mask[t, i], obs[i] = r, 0.0 if (term or trunc) else 1.0, x
        next_v = net.forward(obs)[2][:, -1]
        adv = np.zeros((T, ENVS), np.float32)
        last = np.zeros(ENVS, np.float32)
        for t in reversed(range(T)):
            nv = next_v if t == T - 1 else b_val[t + 1]
            delta = b_rew[t] + GAMMA * nv * b_mask[t] - b_val[t]
            last = delta + GAMMA * LAM * last * b_mask[t]
            adv[t] = last
        ret = (b_val + adv).reshape(-1)
        flat = [b_obs.reshape(-1, d), b_act.reshape(-1), b_logp.reshape(-1), b_val.reshape(-1), adv.reshape(-1)]
        for _ in range(EPOCHS):
            order = rng.permutation(T * ENVS)
            for s in range(0, T * ENVS, BATCH):
                i = order[s : s + BATCH]
                net.adam(loss_grad(net, flat[0][i], flat[1][i], flat[2][i], flat[3][i], flat[4][i], ret[i]))
    return n_up * ENVS * T / (time.perf_counter() - t0)


def tp2p_train(binary: str, frames: int) -> float:
    out = subprocess.run([binary, "train", "--json", "--frames", str(frames)], check=True, capture_output=True, text=True)
    return float(json.loads(out.stdout)["frames_per_s"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=1_000_000, help="tp2p train frames")
    ap.add_argument("--numpy-frames", type=int, default=102_400)
    ap.add_argument("--pairs", type=int, default=1)
    ap.add_argument("--tp2p", default=os.path.join(ROOT, "target", "release", "tp2p"))
    a = ap.parse_args()
    load = os.getloadavg()[0]
    rows = []
    for p in range(a.pairs):
        n = numpy_ppo(a.numpy_frames, seed=p)
        r = tp2p_train(a.tp2p, a.frames)
        rows.append((n, r, r / n))
        print(f"pair {p + 1}: NumPy PPO {n:,.0f} frames/s, tp2p train {r:,.0f} frames/s, ratio {r / n:.1f}", flush=True)
    rows.sort(key=lambda x: x[2])
    n, r, ratio = rows[len(rows) // 2]
    print(
        f"median pair: NumPy {n:,.0f}, tp2p {r:,.0f} frames/s, ratio {ratio:.1f} (target >= 25); "
        f"numpy {np.__version__}, load average {load:.1f}, {os.cpu_count()} CPUs"
    )


if __name__ == "__main__":
    main()
