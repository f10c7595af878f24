#!/usr/bin/env python3
"""The PPO update of `trainer/benches/ppo_update.rs` in PyTorch: the same networks, losses
and step counts, on one thread, for a side-by-side ratio with the candle learner.

One update = the critic's values on the 512-transition buffer (no gradient) and GAE, then
4 epochs × 2 minibatches of 256: the clipped surrogate of both actors (MA-HEAD-Net's fused,
masked three-head policy, eq:logit_mixing, with the entropy of the learned logits), the value
loss, backward, global-norm clipping (actors 0.5, critic 10, apart) and Adam (ε = 1e-5; lr
1.5e-4 base, 3e-4 gates and κ, 5e-4 critic). A full-protocol run makes 2000 updates.

    python3 scripts/bench_ppo_torch.py [--updates N]    # needs torch (pip install torch)
"""
import argparse, time
import torch

torch.set_num_threads(1)
H, U, BUFFER, BATCH, EPOCHS = 128, 2, 512, 256, 4
MASKED = -1e9


def shapes(k, n_int=8):
    d = 3 + 2 * (U - 1) + 6 * k
    return d, (k + 1, 9, n_int), 3 * U + 6 * k


class Actor(torch.nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.l1, self.l2 = torch.nn.Linear(d, H), torch.nn.Linear(H, H)
        self.wh, self.wg = torch.nn.Linear(H, sum(heads)), torch.nn.Linear(H, 3)
        self.log_kappa = torch.nn.Parameter(torch.full((3,), 8.0).log())
        self.heads = heads

    def terms(self, obs, prior, mask, actions):
        h = torch.relu(self.l2(torch.relu(self.l1(obs))))
        z, zeta = self.wh(h), torch.sigmoid(self.wg(h))
        kappa = self.log_kappa.exp()
        logp, ent, off = 0, 0, 0
        for i, n in enumerate(self.heads):
            zh, mh = z[:, off:off + n], mask[:, off:off + n]
            zi = zeta[:, i:i + 1]
            fused = zh * zi + prior[:, off:off + n] * kappa[i] * (1 - zi)
            lsm = torch.log_softmax(fused + mh, 1)
            logp = logp + lsm.gather(1, actions[:, i:i + 1]).squeeze(1)
            learned = torch.log_softmax(zh + mh, 1)
            ent = ent - (learned.exp() * learned).sum(1)
            off += n
        return logp, ent / 3


def critic(s):
    return torch.nn.Sequential(torch.nn.Linear(s, H), torch.nn.ReLU(), torch.nn.Linear(H, H),
                               torch.nn.ReLU(), torch.nn.Linear(H, 1))


def setup(k):
    g = torch.Generator().manual_seed(7)
    d, heads, s = shapes(k)
    out = sum(heads)
    actors = [Actor(d, heads) for _ in range(U)]
    v = critic(s)
    data = []
    for _ in range(U):
        mask = torch.where(torch.rand(BUFFER, out, generator=g) < 0.25, MASKED, 0.0)
        for off in (0, heads[0]):
            mask[:, off] = 0.0  # one allowed action per masked head
        mask[:, heads[0] + heads[1]:] = 0.0
        actions = torch.stack([torch.zeros(BUFFER, dtype=torch.long)] * 3, 1)
        data.append((torch.rand(BUFFER, d, generator=g), torch.rand(BUFFER, out, generator=g),
                     mask, actions, -3 - torch.rand(BUFFER, generator=g)))
    states, rewards = torch.rand(BUFFER, s, generator=g), torch.rand(BUFFER, generator=g) - 0.5
    groups = [{"params": [p for a in actors for p in (*a.l1.parameters(), *a.l2.parameters(),
                                                      *a.wh.parameters())], "lr": 1.5e-4},
              {"params": [p for a in actors for p in (*a.wg.parameters(), a.log_kappa)],
               "lr": 3e-4},
              {"params": list(v.parameters()), "lr": 5e-4}]
    opt = torch.optim.Adam(groups, eps=1e-5)
    return actors, v, data, states, rewards, opt


def update(actors, v, data, states, rewards, opt):
    with torch.no_grad():
        values = v(states).squeeze(1)
        # GAE over plain floats, as the Rust side does it (per-element tensor ops would
        # cost more than the networks).
        vals, rew, out, last = values.tolist(), rewards.tolist(), [0.0] * BUFFER, 0.0
        for t in reversed(range(BUFFER)):
            nxt = vals[t + 1] if t + 1 < BUFFER else 0.0
            last = rew[t] + 0.99 * nxt - vals[t] + 0.99 * 0.95 * last
            out[t] = last
        adv = torch.tensor(out)
        targets = adv + values
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    actor_params = [p for a in actors for p in a.parameters()]
    for _ in range(EPOCHS):
        for idx in torch.randperm(BUFFER).split(BATCH):
            loss = 0.5 * ((v(states[idx]).squeeze(1) - targets[idx]) ** 2).mean()
            for a, (obs, prior, mask, actions, lp_old) in zip(actors, data):
                lp, ent = a.terms(obs[idx], prior[idx], mask[idx], actions[idx])
                ratio = (lp - lp_old[idx]).exp()
                surr = torch.minimum(ratio * adv[idx], ratio.clamp(0.9, 1.1) * adv[idx])
                loss = loss - surr.mean() - 0.01 * ent.mean()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(actor_params, 0.5)
            torch.nn.utils.clip_grad_norm_(v.parameters(), 10.0)
            opt.step()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--updates", type=int, default=30, help="timed updates per scenario")
    a = ap.parse_args()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread")
    for k in (20, 40):
        net = setup(k)
        update(*net)  # warm-up
        t0 = time.perf_counter()
        for _ in range(a.updates):
            update(*net)
        per = (time.perf_counter() - t0) / a.updates
        print(f"K={k}: {per * 1e3:.1f} ms per update; 2000 updates (full protocol) {per * 2000:.0f} s")


if __name__ == "__main__":
    main()
