"""How far bf16 moves the PPO ratio of a rollout's own actions, before and after ``match_behaviour``.

    python benchmarks/bf16_ratio.py                                   # the released DreamWaQ++ checkpoint
    python benchmarks/bf16_ratio.py runs/dreamwaqpp/checkpoint.pt     # any checkpoint

Collects one batch (the checkpoint's config at its own robots and steps, the PPO iterate's weights, fresh episodes)
with the fp32 rollout policy, then computes the log-probability of the batch's actions with the update's actor
under ``torch.autocast(bfloat16)`` and prints, over the batch, the mean and largest |r - 1| of the ratio
r = exp(log pi_bf16 - log pi_rollout) and the share of actions with |r - 1| above PPO's clip range (0.2): for the
eager actor, for the compiled actor (the update's), and for the compiled actor after
``FusedDreamWaQppLoss.match_behaviour`` (which the bf16 update runs before its first step; it recomputes the
behaviour's log-probs without gradients, the ratio's numerator here comes from the gradient pass, as in the update).
No PPO step is taken.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import torch

from dwqpp.objectives.fused_loss import LOC, SCALE, FusedDreamWaQppLoss
from dwqpp.training.checkpoint import read_policy
from dwqpp.training.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]


class _Collected(Exception):
    """Raised by the stand-in update once the batch is gathered: one batch, no PPO step."""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", nargs="?", default=str(ROOT / "checkpoints" / "dreamwaqpp" / "checkpoint.pt"))
    p.add_argument("--chunk", type=int, default=1024)
    a = p.parse_args()
    state, cfg, _ = read_policy(a.checkpoint, "raw")
    cfg = dataclasses.replace(cfg, iterations=1, checkpoint_every=10_000, resume=False,
                              out_dir=tempfile.mkdtemp(prefix="dwqpp_bf16_ratio_"))
    trainer = Trainer(cfg)
    trainer.loss.load_state_dict(state)
    batches: list[dict] = []

    def measure(batch) -> dict[str, float]:
        with torch.no_grad():
            trainer.gae(batch)
        fp32 = FusedDreamWaQppLoss(trainer.loss)
        batches.append(fp32.gather(batch.reshape(-1)))
        raise _Collected

    trainer._update = measure  # pyright: ignore[reportAttributeAccessIssue]
    try:
        trainer.run()
    except _Collected:
        pass
    data = batches[0]
    eager = FusedDreamWaQppLoss(trainer.loss, precision="bf16")
    compiled = FusedDreamWaQppLoss(trainer.loss, compile=True, precision="bf16")
    n = data[LOC].shape[0]
    print(f"{a.checkpoint}: {n} rollout actions, action std mean {float(data[SCALE].mean()):.3f}")
    print(f"{'bf16 actor':>32} {'mean |r-1|':>11} {'max |r-1|':>10} {'|r-1| > 0.2':>12}")
    rollout_log_prob = data[eager.log_prob].clone()
    for name, fused, match in (("eager", eager, False), ("compiled", compiled, False),
                               ("compiled after match_behaviour", compiled, True)):
        v = dict(data)
        if match:
            fused.match_behaviour(v, a.chunk)
        old = v[fused.log_prob]
        with torch.enable_grad():                                          # as the update's gradient pass
            new = fused.policy_on(v, a.chunk)[2].detach()                  # [N*T]
        dev = (new - old.reshape(-1)).exp().sub(1.0).abs()                 # [N*T]
        print(f"{name:>32} {float(dev.mean()):>11.4f} {float(dev.max()):>10.4f} "
              f"{100 * float((dev > 0.2).float().mean()):>11.1f}%")
    assert torch.equal(data[eager.log_prob], rollout_log_prob)             # the batch itself was left as collected


if __name__ == "__main__":
    main()
