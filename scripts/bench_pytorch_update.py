#!/usr/bin/env python3
"""PyTorch doing the same full learner update as `skillspace bench learner` (agent/learner_bench.cpp).

Paper sizes: observation 34, action 9 (bounds ±1), z 3 (Gaussian embedding), history H = 3, B = 32 sequences,
N steps each, M action samples for E_π Q', T tasks, default LearnerConfig (variant embedding, policy 100-100,
critic 200-200, inference 100-100, ELU, α1 1e-4, α2 1e-5, α3 1e-4, γ 0.99, Adam lr 1e-4).

One update, the same passes as SkillLearner::update (agent/skill_learner.cpp):
  noise       ε' (A × M·BN), ε_a (A × BN), ε_z (d_z × BN)
  inference   forward on [s^H, u] (kept for its backward), log q(z|a, s^H)
  embedding   forward on one-hot(t), log p(z|t) of the replayed z
  policy      one forward over [s, z; s', z] (2 BN columns): log π(u|s,z), H[π] and the actions a' at s'
  targets     r̂, c_k, one target-critic forward over [s', a', z, t; s, u, z, t] ((M+1) BN columns), Retrace
  critic      forward at (s, u), ½ mean (Q − Q_ret)², backward into ω
  actor       embedding forward, z = μ + σ ε_z, policy forward at (s, z), a = μ + σ ε_a, critic forward at
              (s, a, z, t), backward through the critic's input only (torch.autograd.grad w.r.t. θ and φ),
              into θ and φ
  inference   backward of −mean log q into ψ (reusing the forward above)
  apply       the finiteness check of every gradient, 4 Adam steps, ω' ← ω every 100 updates
Differences, each in PyTorch's favour or neutral: the Retrace recursion is written on the differences
Q_ret − Q' (2 tensor ops per step instead of a scalar loop); the clamps use PyTorch's own gradient (0 outside
the bounds) instead of skillspace's `inward` mode (no parameter of the benchmark reaches a bound, so the
gradients are the same); no statistics (UpdateStats) are computed beyond the losses. Adam is torch.optim.Adam
with its defaults (PyTorch 1.13 on the CPU: the per-tensor loop, foreach off).

Prints one CSV line per configuration: benchmark,tasks,sequences,sequence_length,action_samples,median_us,cpu_us
"""
import argparse
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

torch.set_num_threads(1)
torch.set_num_interop_threads(1)

S, A, DZ, H = 34, 9, 3, 3
ALPHA1, ALPHA2, ALPHA3, GAMMA = 1e-4, 1e-5, 1e-4, 0.99
LOG2PI = math.log(2 * math.pi)


def mlp(sizes, out_scale=1.0):
    layers = []
    for i in range(len(sizes) - 1):
        lin = torch.nn.Linear(sizes[i], sizes[i + 1])
        if i + 2 < len(sizes):
            torch.nn.init.normal_(lin.weight, 0, math.sqrt(2.0 / sizes[i]))
        else:
            torch.nn.init.xavier_uniform_(lin.weight)
            lin.weight.data *= out_scale
        torch.nn.init.zeros_(lin.bias)
        layers.append(lin)
    return layers


def forward(layers, x):
    for i, lin in enumerate(layers):
        x = F.linear(x, lin.weight, lin.bias)
        if i + 1 < len(layers):
            x = F.elu(x)
    return x


def params(layers):
    return [p for lin in layers for p in lin.parameters()]


def log_density(x, mu, log_std):  # per row (sample), summed over the last dimension
    return (-0.5 * ((x - mu) * torch.exp(-log_std)) ** 2 - log_std).sum(-1) - 0.5 * x.shape[-1] * LOG2PI


def entropy(log_std):
    return log_std.sum(-1) + 0.5 * log_std.shape[-1] * (1.0 + LOG2PI)


class Learner:
    def __init__(self, T, B, N, M):
        self.T, self.B, self.N, self.M = T, B, N, M
        critic_in = S + A + DZ + T
        self.policy = mlp([S + DZ, 100, 100, 2 * A], 0.1)
        with torch.no_grad():
            self.policy[-1].bias[A:] = -0.5
        self.critic = mlp([critic_in, 200, 200, 1])
        self.critic_target = mlp([critic_in, 200, 200, 1])
        self.copy_target()
        self.embedding = mlp([T, 2 * DZ])
        with torch.no_grad():
            self.embedding[0].weight[DZ:] = 0
        self.inference = mlp([S * (H + 1) + A, 100, 100, 2 * DZ])
        for p in params(self.critic_target):
            p.requires_grad_(False)
        self.nets = [self.policy, self.critic, self.embedding, self.inference]
        self.adams = [torch.optim.Adam(params(n), lr=1e-4, betas=(0.9, 0.999), eps=1e-8) for n in self.nets]
        self.actor_params = params(self.policy) + params(self.embedding)
        self.eye = torch.eye(T)
        self.updates = 0

    def copy_target(self):
        with torch.no_grad():
            for a, b in zip(params(self.critic_target), params(self.critic)):
                a.copy_(b)

    def update(self, b):
        BN, M, T = self.B * self.N, self.M, self.T
        eps_next = torch.randn(M * BN, A)
        eps_a = torch.randn(BN, A)
        eps_z = torch.randn(BN, DZ)
        s, s_next, u, z, onehot = b["s"], b["s_next"], b["u"], b["z"], b["onehot"]
        valid = b["valid"]
        n_valid = max(1.0, float(b["n_valid"]))
        w = valid / n_valid

        # log q_ψ(z|a, s^H), its forward reused by the inference gradient
        inf_raw = forward(self.inference, torch.cat([b["s_hist"], u], 1))
        log_q = log_density(z, inf_raw[:, :DZ], inf_raw[:, DZ:].clamp(-5.0, 2.0))
        with torch.no_grad():
            emb = forward(self.embedding, self.eye)
            log_pz = log_density(z, emb[b["task"], :DZ], emb[b["task"], DZ:].clamp(-5.0, 2.0))
            # π at (s, z) and (s', z): one pass over 2 BN rows
            raw = forward(self.policy, torch.cat([torch.cat([s, z], 1), torch.cat([s_next, z], 1)], 0))
            mean = torch.tanh(raw[:, :A])
            log_std = raw[:, A:].clamp(-5.0, 0.0)
            log_pi = log_density(u, mean[:BN], log_std[:BN])
            r_hat = (b["r"] + ALPHA2 * log_q.detach() + ALPHA3 * entropy(log_std[:BN])) * valid
            c = torch.clamp(torch.exp(log_pi - b["log_b_u"]), max=1.0)
            a_next = (mean[BN:] + torch.exp(log_std[BN:]) * eps_next.view(M, BN, A)).reshape(M * BN, A)
            zt = torch.cat([z, onehot], 1)
            x_tgt = torch.cat([torch.cat([s_next.repeat(M, 1), a_next, zt.repeat(M, 1)], 1),
                               torch.cat([s, u, zt], 1)], 0)
            q_all = forward(self.critic_target, x_tgt)[:, 0]
            v_next = q_all[:M * BN].view(M, BN).mean(0)
            q_tgt = q_all[M * BN:]
            # Retrace on differences d_j = Q_ret_j − Q'_j: d_j = δ_j + γ c_{j+1} d_{j+1} (masked), per sequence
            delta = (r_hat + GAMMA * (1.0 - b["terminal"]) * v_next - q_tgt).view(self.B, self.N)
            gc = (GAMMA * c * valid).view(self.B, self.N)
            cont = (1.0 - b["terminal"]).view(self.B, self.N)
            d = torch.empty(self.B, self.N)
            d[:, -1] = delta[:, -1]
            for j in range(self.N - 2, -1, -1):
                d[:, j] = delta[:, j] + gc[:, j + 1] * cont[:, j] * d[:, j + 1]
            q_ret = (d.view(BN) + q_tgt) * valid

        # critic: ½ mean (Q − Q_ret)²
        q = forward(self.critic, torch.cat([s, u, zt], 1))[:, 0]
        critic_loss = 0.5 * (w * (q - q_ret) ** 2).sum()
        critic_loss.backward()

        # actor and embedding: −(mean_j w_j [Q(s, a; z, t) + α3 H[π]] + α1 mean_t H[p(z|t)])
        emb = forward(self.embedding, self.eye)
        e_mu, e_ls = emb[:, :DZ], emb[:, DZ:].clamp(-5.0, 2.0)
        z_new = e_mu[b["task"]] + torch.exp(e_ls[b["task"]]) * eps_z
        raw = forward(self.policy, torch.cat([s, z_new], 1))
        log_std = raw[:, A:].clamp(-5.0, 0.0)
        a = torch.tanh(raw[:, :A]) + torch.exp(log_std) * eps_a
        q_a = forward(self.critic, torch.cat([s, a, z_new, onehot], 1))[:, 0]
        actor_obj = (w * (q_a + ALPHA3 * entropy(log_std))).sum() + ALPHA1 * entropy(e_ls).mean()
        grads = torch.autograd.grad(-actor_obj, self.actor_params)  # through the critic's input only
        for p, g in zip(self.actor_params, grads):
            p.grad = g

        # inference: −mean log q
        (-(w * log_q).sum()).backward()

        # every gradient finite, then 4 Adam steps, the target copy every 100 updates
        finite = all(bool(torch.isfinite(p.grad).all()) for n in self.nets for p in params(n))
        if finite:
            for opt in self.adams:
                opt.step()
            self.updates += 1
            if self.updates % 100 == 0:
                self.copy_target()
        for opt in self.adams:
            opt.zero_grad(set_to_none=False)
        return float(critic_loss)


def make_batch(T, B, N, M, gen):
    BN = B * N
    # as the replay samples them (episodes of 100 steps): a sequence stops at its episode's end
    start = torch.randint(0, 100, (B,), generator=gen)
    steps = start.view(B, 1) + torch.arange(N).view(1, N)
    valid = (steps < 100).float().view(BN)
    terminal = torch.zeros(BN)
    task = torch.randint(0, T, (B,), generator=gen).repeat_interleave(N)
    return {
        "s": torch.randn(BN, S, generator=gen), "s_next": torch.randn(BN, S, generator=gen),
        "u": torch.randn(BN, A, generator=gen), "z": torch.randn(B, DZ, generator=gen).repeat_interleave(N, 0),
        "s_hist": torch.randn(BN, S * (H + 1), generator=gen), "r": torch.randn(BN, generator=gen) * valid,
        "log_b_u": torch.full((BN,), -5.0), "valid": valid, "n_valid": valid.sum(), "terminal": terminal,
        "task": task, "onehot": F.one_hot(task, T).float(),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--sequences", type=int, default=32)
    ap.add_argument("--sequence-length", type=int, default=8)
    ap.add_argument("--action-samples", type=int, default=1)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--header", action="store_true")
    o = ap.parse_args()
    torch.manual_seed(1)
    gen = torch.Generator().manual_seed(2)
    learner = Learner(o.tasks, o.sequences, o.sequence_length, o.action_samples)
    batches = [make_batch(o.tasks, o.sequences, o.sequence_length, o.action_samples, gen) for _ in range(8)]
    wall, cpu = [], []
    for i in range(o.updates + 20):
        b = batches[i % len(batches)]
        t0, c0 = time.perf_counter(), time.thread_time()
        learner.update(b)
        t1, c1 = time.perf_counter(), time.thread_time()
        if i >= 20:
            wall.append(1e6 * (t1 - t0))
            cpu.append(1e6 * (c1 - c0))
    wall.sort()
    cpu.sort()
    if o.header:
        print("benchmark,tasks,sequences,sequence_length,action_samples,median_us,cpu_us")
    print(f"pytorch_update,{o.tasks},{o.sequences},{o.sequence_length},{o.action_samples},"
          f"{wall[len(wall) // 2]:.1f},{cpu[len(cpu) // 2]:.1f}")


if __name__ == "__main__":
    main()
