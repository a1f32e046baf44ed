"""Cost of the DreamWaQ++ networks on CPU: deployed latency and PPO-update cost, against blind DreamWaQ.

1. Deployed path (encoders + actor, batch 1, one thread): eager and ``torch.jit.trace``, median of many runs.
2. Training cost: forward + backward of a representative loss (PPO surrogate + value + estimation + both VAEs +
   contrastive) for one PPO minibatch, DreamWaQ++ against blind DreamWaQ, paper widths and ``cpu_context_cfg``.
3. PointNet sweep: points per scan P (K scans) x widths x confidence filter, forward + backward per minibatch.
4. An estimate of the whole training iteration (rollout + update), DreamWaQ++ / blind, from the numbers above and
   the rollout costs of REFERENCE section 6 (flags below); the target is <= 2.5x.

Timings are min and median over repeats; the machine is shared, so take the min as the cost and treat all figures
as provisional. Run: ``python benchmarks/inference.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from dataclasses import replace

import torch
from torch import Tensor, nn

from dwqpp.modules import (
    Actor,
    ActorCriticCfg,
    BlindPolicyModule,
    ContextCfg,
    Critic,
    DeployedBlindPolicy,
    DeployedPolicy,
    DreamWaQEncoder,
    DreamWaQppEncoder,
    HeightEncoder,
    PointEncoder,
    PolicyModule,
    cpu_context_cfg,
    dreamwaq_cfg,
)

PRIV_DIM = 48  # privileged state size used here (the env's exact D_priv changes nothing measurable)


def timeit(fn: Callable[[], object], repeats: int, warmup: int = 2) -> tuple[float, float]:
    """(min, median) wall time of ``fn`` in ms."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return min(ts), statistics.median(ts)


def inputs(n: int, cfg: ContextCfg, points: int, generator: torch.Generator) -> dict[str, Tensor]:
    """Random batch with the observation layout (masks ~10 % invalid)."""
    g = generator
    return {
        "proprio": torch.randn(n, cfg.proprio_dim, generator=g),
        "proprio_history": torch.randn(n, cfg.history, cfg.proprio_dim, generator=g),
        "memory_points": torch.randn(n, points, 3, generator=g),
        "memory_mask": torch.rand(n, points, generator=g) > 0.1,
        "v_true": torch.randn(n, 3, generator=g),
        "boot_mask": torch.rand(n, 1, generator=g) > 0.5,
        "action": torch.randn(n, 12, generator=g),
        "adv": torch.randn(n, generator=g),
        "privileged": torch.randn(n, PRIV_DIM, generator=g),
        "height_scan": torch.randn(n, cfg.height_dim, generator=g),
        "o_next": torch.randn(n, cfg.proprio_dim, generator=g),
    }


def kl(mu: Tensor, sigma: Tensor) -> Tensor:
    """KL(N(mu, sigma) || N(0, I)), mean over dims (REFERENCE section 3)."""
    return (0.5 * (mu.pow(2) + sigma.pow(2) - 1.0) - sigma.clamp(min=1e-6).log()).mean()


def make_nets(cfg: ContextCfg, ac: ActorCriticCfg, blind: bool) -> tuple[nn.Module, Critic, HeightEncoder | None]:
    """Policy module, critic and (DreamWaQ++ only) height encoder."""
    critic = Critic(PRIV_DIM, cfg.height_dim, ac)
    if blind:
        return BlindPolicyModule(DreamWaQEncoder(cfg), Actor(cfg.z_p, ac)), critic, None
    return PolicyModule(DreamWaQppEncoder(cfg), Actor(cfg.z_pe, ac)), critic, HeightEncoder(cfg.height_dim, cfg.z_pe)


def train_step(policy: nn.Module, critic: Critic, h_enc: HeightEncoder | None, b: dict[str, Tensor]) -> None:
    """Forward + backward of the summed losses of one PPO minibatch (representative, not the objectives code)."""
    if h_enc is None:
        out = policy(b["proprio"], b["proprio_history"], b["v_true"], b["boot_mask"])
    else:
        out = policy(
            b["proprio"], b["proprio_history"], b["memory_points"], b["memory_mask"], b["v_true"], b["boot_mask"]
        )
    logp = torch.distributions.Normal(out.loc, out.scale).log_prob(b["action"]).sum(-1)
    loss = -(logp * b["adv"]).mean() + critic(b["privileged"], b["height_scan"]).pow(2).mean()
    loss = loss + (out.v_hat - b["v_true"]).pow(2).mean() + (out.o_next_hat - b["o_next"]).pow(2).mean()
    loss = loss + kl(out.mu_p, out.sigma_p)
    if h_enc is not None:
        loss = loss + (out.h_hat - b["height_scan"]).pow(2).mean() + kl(out.mu_pe, out.sigma_pe)
        loss = loss + (out.z_pe - h_enc(b["height_scan"])).pow(2).mean()
    loss.backward()


def rollout_step(policy: nn.Module, b: dict[str, Tensor], blind: bool) -> None:
    """Policy inference for a rollout step (no grad)."""
    with torch.no_grad():
        if blind:
            policy(b["proprio"], b["proprio_history"], b["v_true"], b["boot_mask"])
        else:
            policy(
                b["proprio"], b["proprio_history"], b["memory_points"], b["memory_mask"], b["v_true"], b["boot_mask"]
            )


def deployed_latency(args: argparse.Namespace, gen: torch.Generator) -> None:
    """Section 1: batch-1 latency on one thread."""
    torch.set_num_threads(1)
    print(f"\n== 1. deployed policy, batch 1, 1 thread, median of {args.runs} runs [ms] ==")
    ac = ActorCriticCfg()
    rows = [
        ("DreamWaQ++ paper widths", ContextCfg(), False),
        ("DreamWaQ++ cpu_context_cfg", cpu_context_cfg(), False),
        ("DreamWaQ blind (MLP CENet)", dreamwaq_cfg(), True),
    ]
    for name, cfg, blind in rows:
        b = inputs(1, cfg, args.points_per_scan * args.scans, gen)
        if blind:
            net: nn.Module = DeployedBlindPolicy(DreamWaQEncoder(cfg), Actor(cfg.z_p, ac)).eval()
            ex: tuple[Tensor, ...] = (b["proprio"], b["proprio_history"])
        else:
            net = DeployedPolicy(DreamWaQppEncoder(cfg), Actor(cfg.z_pe, ac)).eval()
            ex = (b["proprio"], b["proprio_history"], b["memory_points"], b["memory_mask"])
        with torch.no_grad():
            traced = torch.jit.trace(net, ex)
            eager = timeit(lambda net=net, ex=ex: net(*ex), args.runs, warmup=20)[1]
            jit = timeit(lambda traced=traced, ex=ex: traced(*ex), args.runs, warmup=20)[1]
        kp = 0 if blind else args.points_per_scan * args.scans
        print(f"{name:32s} K*P={kp:4d}  eager {eager:6.3f}  trace {jit:6.3f}")


def training_cost(args: argparse.Namespace, gen: torch.Generator) -> dict[str, tuple[float, float]]:
    """Section 2: PPO-minibatch forward + backward and rollout inference, DreamWaQ++ vs blind."""
    torch.set_num_threads(args.threads)
    n, pts = args.batch, args.points_per_scan * args.scans
    print(f"\n== 2. one PPO minibatch, N={n}, K*P={pts}, {args.threads} threads: forward+backward, "
          f"and rollout inference at N={args.envs} [ms, min / median] ==")  # fmt: skip
    ac = ActorCriticCfg(actor_hidden=args.ac_hidden, critic_hidden=args.ac_hidden)
    rows = [
        ("DreamWaQ blind (MLP CENet)", dreamwaq_cfg(), True),
        ("DreamWaQ++ cpu_context_cfg", cpu_context_cfg(), False),
        ("DreamWaQ++ cpu_context_cfg conf=none", replace(cpu_context_cfg(), confidence="none"), False),
    ]
    if not args.quick:
        rows.append(("DreamWaQ++ paper widths", ContextCfg(), False))
    res = {}
    for name, cfg, blind in rows:
        policy, critic, h_enc = make_nets(cfg, ac, blind)
        b, br = inputs(n, cfg, pts, gen), inputs(args.envs, cfg, pts, gen)
        fb = timeit(lambda p=policy, c=critic, h=h_enc, b=b: train_step(p, c, h, b), args.repeats, warmup=1)
        ro = timeit(lambda p=policy, b=br, bl=blind: rollout_step(p, b, bl), args.repeats, warmup=1)
        res[name] = (fb[0], ro[0])
        print(f"{name:38s} fwd+bwd {fb[0]:7.1f} / {fb[1]:7.1f}   rollout {ro[0]:6.1f} / {ro[1]:6.1f}")
    blind_fb, blind_ro = res[rows[0][0]]
    print("\n== 4. estimated iteration (REFERENCE section 6 rollout costs; networks from the min above) ==")
    print(f"   {args.steps} steps x ({args.env_ms} ms env + network) + scans {args.scan_ms} ms/step (DreamWaQ++ only)"
          f" + {args.minibatches} minibatches x fwd+bwd")  # fmt: skip
    t_blind = args.steps * (args.env_ms + blind_ro) + args.minibatches * blind_fb
    for name, (fb, ro) in res.items():
        t = args.steps * (args.env_ms + ro) + args.minibatches * fb
        if name != rows[0][0]:
            t += args.steps * args.scan_ms
        print(f"{name:38s} {t / 1e3:6.2f} s  ({t / t_blind:4.2f}x blind)")
    return res


def pointnet_sweep(args: argparse.Namespace, gen: torch.Generator) -> None:
    """Section 3: PointNet forward + backward per minibatch over P, widths and filter; measured at a sub-batch."""
    torch.set_num_threads(args.threads)
    sub = args.sweep_batch
    scale = args.batch / sub
    print(f"\n== 3. PointNet forward+backward, K={args.scans}, per {args.batch}-minibatch [ms, min, measured at "
          f"N={sub} x {scale:g}]; 'bf16' = torch.autocast(bfloat16) ==")  # fmt: skip
    ps = (32, 64) if args.quick else (32, 48, 64, 96, 192)
    widths = ((16, 32), (32, 64)) if args.quick else ((16, 32), (32, 64), (64, 128))
    print(f"{'widths':10s} {'filter':8s} " + " ".join(f"P={p:<4d}fp32 bf16 " for p in ps))
    for w in widths:
        for conf in ("none", "point"):
            enc = PointEncoder(w, conf)
            cells = []
            for p in ps:
                pts = torch.randn(sub, args.scans * p, 3, generator=gen)
                mask = torch.rand(sub, args.scans * p, generator=gen) > 0.1

                def fp32(enc: PointEncoder = enc, pts: Tensor = pts, mask: Tensor = mask) -> None:
                    enc(pts, mask).sum().backward()

                def bf16(enc: PointEncoder = enc, pts: Tensor = pts, mask: Tensor = mask) -> None:
                    with torch.autocast("cpu", dtype=torch.bfloat16):
                        out = enc(pts, mask)
                    out.float().sum().backward()

                t32 = timeit(fp32, args.repeats, warmup=1)[0] * scale
                t16 = timeit(bf16, args.repeats, warmup=1)[0] * scale
                cells.append(f"{t32:8.0f} {t16:5.0f} ")
            print(f"{w!s:10s} {conf:8s} " + " ".join(cells), flush=True)


def main() -> None:
    """Parse flags and run the three sections."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer runs and a smaller sweep")
    ap.add_argument("--runs", type=int, default=500, help="batch-1 latency runs")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each training-cost measurement")
    ap.add_argument("--points-per-scan", type=int, default=32, help="P for sections 1-2")
    ap.add_argument("--scans", type=int, default=5, help="K, scans in the memory")
    ap.add_argument("--batch", type=int, default=6144, help="PPO minibatch")
    ap.add_argument("--sweep-batch", type=int, default=1024, help="sub-batch the sweep is measured at")
    ap.add_argument("--envs", type=int, default=1024, help="robots per rollout step")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--ac-hidden", type=int, nargs="+", default=[512, 256, 128], help="actor/critic widths")
    ap.add_argument("--steps", type=int, default=24, help="rollout steps per iteration")
    ap.add_argument("--minibatches", type=int, default=20, help="epochs x minibatches")
    ap.add_argument("--env-ms", type=float, default=34.0, help="physics + env glue per step at N=1024 [ms]")
    ap.add_argument("--scan-ms", type=float, default=28.0, help="depth scan (10 Hz) per policy step [ms]")
    ap.add_argument("--sections", type=int, nargs="+", default=[1, 2, 3])
    args = ap.parse_args()
    args.ac_hidden = tuple(args.ac_hidden)
    if args.quick:
        args.runs, args.repeats = 200, 3
    gen = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    if 1 in args.sections:
        deployed_latency(args, gen)
    if 2 in args.sections:
        training_cost(args, gen)
    if 3 in args.sections:
        pointnet_sweep(args, gen)


if __name__ == "__main__":
    main()
