"""The PPO loop (DreamWaQ++ Eq. 1 + auxiliary objectives): collect -> GAE -> epochs of minibatch updates -> schedules.

A run lives in ``cfg.out_dir``: ``checkpoint.pt`` (written atomically every ``checkpoint_every`` iterations and at
the end), ``metrics.csv`` (one row per iteration), TorchRL CSV and TensorBoard logs. ``resume=True`` restores the
iteration, the networks, the optimizer and its learning rate, beta, p_boot, the reward and terrain curricula and the
random generators, so the schedules continue where they stopped. With ``ppo.ema_decay > 0`` the checkpoint also holds
an average of the weights (``model_ema``, training/averaging.py) that evaluation, export and play read by default.
The minibatch losses come from :class:`FusedDreamWaQppLoss` (``ppo.fused``, default: plain tensors gathered once per
iteration, actor and critic compiled with ``ppo.compile``) or from the TorchRL :class:`DreamWaQppLoss` itself; both
give the same losses and gradients (``tests/objectives/test_fused_loss.py``).
"""

from __future__ import annotations

import csv
import math
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import cast

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.objectives.value import GAE
from tqdm import tqdm

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.objectives.dreamwaqpp_loss import sum_losses
from dwqpp.objectives.fused_loss import FusedDreamWaQppLoss, native_bf16
from dwqpp.objectives.reward_curriculum import RewardCurriculum
from dwqpp.training.averaging import WeightAverage
from dwqpp.training.build import make_agent, make_env
from dwqpp.training.checkpoint import resume_source, save_checkpoint
from dwqpp.training.collect import make_collector, sync_collector
from dwqpp.training.config import TrainCfg
from dwqpp.training.curve import plot_learning_curve
from dwqpp.training.logs import continue_metrics_csv, run_loggers
from dwqpp.training.seeding import generator
from dwqpp.training.state import TrainerState
from dwqpp.training.step_undo import StepUndo, policy_kl

METRICS = ("iteration", "frames", "wall_s", "fps", "reward_per_step", "episode_return", "episode_length",
           "track_err_xy", "terrain_level", "falls", "nonfinite_resets", "lr", "beta_p", "beta_e", "p_boot",
           "loss_objective", "loss_critic", "loss_entropy", "loss_estimation", "loss_vae_p", "loss_vae_e",
           "loss_contrastive", "loss_versatility", "recon_p", "recon_e", "kl_approx", "kl_gauss", "skipped_updates",
           "estimation_rmse", "kl_p", "kl_p_active", "kl_e", "kl_e_active", "box_overflow", "kl_max", "kl_stop",
           "action_clipped", "action_std")


class SetupError(ValueError):
    """A run this machine cannot start as configured; the message names the field and what to change."""


class Trainer(TrainerState):
    """Owns the env, the agent, the optimizer and the schedules of one run."""

    def __init__(self, cfg: TrainCfg) -> None:
        if cfg.torch_threads > 0:
            torch.set_num_threads(cfg.torch_threads)
        self.cfg = cfg
        self.out = Path(cfg.out_dir)
        source = resume_source(cfg) if cfg.resume else None           # refused here, before any work starts
        device = cfg.env.device
        if cfg.ppo.precision == "bf16" and not native_bf16(device):
            raise SetupError(f"ppo.precision bf16: {device} has no native bf16 arithmetic (CPU: AVX512-BF16 or AMX), "
                             "where it runs slower than fp32; use --ppo.precision fp32")
        self.out.mkdir(parents=True, exist_ok=True)
        self.env = make_env(cfg, seed=cfg.seed)
        self.agent = make_agent(cfg, seed=cfg.seed)
        self.loss = self.agent.loss
        self.fused = (FusedDreamWaQppLoss(self.loss, compile=cfg.ppo.compile, precision=cfg.ppo.precision)
                      if cfg.ppo.fused else None)
        self.gae = GAE(gamma=cfg.ppo.gamma, lmbda=cfg.ppo.lmbda, value_network=self.agent.critic, average_gae=False)
        self.params = [p for p in self.loss.parameters() if p.requires_grad]
        self.optim = torch.optim.Adam(self.params, lr=cfg.ppo.lr)
        self._undo = StepUndo(self.params, self.optim)                     # trust-region guard (ppo.max_kl)
        self.lr = cfg.ppo.lr
        self.average = WeightAverage(self.loss, cfg.ppo.ema_decay) if cfg.ppo.ema_decay > 0 else None
        self.curriculum = RewardCurriculum(cfg.reward_curriculum, cfg.style_weights())
        self.iteration = 0
        self.frames = 0
        self.wall = 0.0
        self.shuffle = generator(cfg.seed, "shuffle")
        self.running_return = torch.zeros(cfg.env.num_envs)
        self.running_length = torch.zeros(cfg.env.num_envs)
        if source is not None:
            self.load_state_dict(source[1], str(source[0]))
        self.base_env.set_reward_weights(self.curriculum.weights())
        self._fields = (METRICS + tuple(f"level_{k}" for k in sorted(set(cfg.env.terrain.columns)))  # metrics.csv
                        + tuple(f"rew_{n}" for n in self.base_env.reward_term_names))
        self._fields = continue_metrics_csv(self.out / "metrics.csv", self._fields, self.iteration)
        self._loggers = run_loggers(self.out, self.iteration)          # no duplicate steps after a resume

    # ------------------------------------------------------------------------------------------------ loop
    def run(self, on_iteration: Callable[[dict[str, float]], None] | None = None) -> list[dict[str, float]]:
        """Train until ``cfg.iterations`` (or ``cfg.max_minutes``); returns the metrics rows of this call."""
        cfg = self.cfg
        if self.iteration >= cfg.iterations:                         # a finished run resumed: nothing to collect
            return []
        collector = make_collector(cfg, self.env, self.agent.rollout_policy, reward_weights=self.curriculum.weights())
        rows: list[dict[str, float]] = []
        bar = tqdm(total=cfg.iterations, initial=self.iteration, desc="train", unit="it", dynamic_ncols=True)
        start = time.perf_counter() - self.wall
        t_last = time.perf_counter()
        try:
            for batch in collector:
                if self.iteration >= cfg.iterations:
                    break
                row = self._update(batch)
                if self.average is not None:
                    self.average.update()                                     # after any undone step
                sync_collector(collector, self.agent.rollout_policy, self.curriculum.weights())  # Ray workers only
                self.iteration += 1
                self.frames += batch.numel()
                now = time.perf_counter()
                self.wall = now - start
                row |= {"iteration": self.iteration, "frames": self.frames, "wall_s": self.wall,
                        "fps": batch.numel() / max(now - t_last, 1e-9)}
                t_last = now
                rows.append(row)
                self._log(row)
                bar.update(1)
                bar.set_postfix(rew=f"{row['reward_per_step']:.3f}", track=f"{row['track_err_xy']:.2f}",
                                level=f"{row['terrain_level']:.2f}", fps=f"{row['fps']:.0f}")
                if on_iteration is not None:
                    on_iteration(row)
                done = self.iteration >= cfg.iterations
                out_of_time = cfg.max_minutes > 0 and self.wall > 60 * cfg.max_minutes
                keep = (cfg.keep_every > 0 and self.iteration % cfg.keep_every == 0) or (
                    cfg.keep_at_end and (done or out_of_time))
                if done or out_of_time or keep or self.iteration % cfg.checkpoint_every == 0:
                    save_checkpoint(self.out / "checkpoint.pt", self.state_dict())
                if keep:
                    shutil.copyfile(self.out / "checkpoint.pt", self.out / f"checkpoint_it{self.iteration:05d}.pt")
                if done or out_of_time:
                    break
        finally:
            bar.close()
            collector.shutdown()
        if (self.out / "metrics.csv").exists():
            plot_learning_curve(self.out / "metrics.csv", self.out / "learning_curve.png")
        return rows

    # ------------------------------------------------------------------------------------------------ one update
    def _update(self, batch: TensorDictBase) -> dict[str, float]:
        ppo = self.cfg.ppo
        stats = self._rollout_stats(batch)
        with torch.no_grad():
            self.gae(batch)                                                   # advantage, value_target [N, T, 1]
        flat = batch.reshape(-1)
        n = flat.numel()
        data = self.fused.gather(flat) if self.fused is not None else None  # plain tensors, gathered once
        if self.fused is not None and data is not None:
            self.fused.match_behaviour(data, ppo.chunk)                      # bf16: ratio 1 before any step

        def loss_on(rows: torch.Tensor) -> Mapping[str, torch.Tensor]:
            return self.fused(data, rows) if self.fused is not None and data is not None else self.loss(flat[rows])

        mb = n // ppo.minibatches
        sums: dict[str, float] = {}
        count, skipped, kl_max, kl_stop = 0, 0, 0.0, 0
        undo = self._undo if ppo.max_kl > 0 else None
        stepped = False
        for _ in range(ppo.epochs):
            perm = torch.randperm(n, generator=self.shuffle)
            for k in range(ppo.minibatches):
                idx = perm[k * mb:(k + 1) * mb]
                self.optim.zero_grad(set_to_none=True)
                parts, finite = [], True
                for c in range(0, idx.numel(), ppo.chunk):                    # gradient accumulation
                    sub = idx[c:c + ppo.chunk]
                    out = loss_on(sub)
                    total = sum_losses(out)
                    if not torch.isfinite(total):                             # never step on a non-finite loss
                        finite = False
                        break
                    (total * (sub.numel() / idx.numel())).backward()
                    parts.append((sub.numel() / idx.numel(), out))
                if not finite:
                    skipped += 1
                    continue
                kl = policy_kl(parts)                                        # rollout policy vs the policy now
                kl_max = max(kl_max, kl)
                if undo is not None and kl > ppo.max_kl:                      # the last step left the trust region:
                    if stepped:                                               # take it back, stop this iteration
                        undo.restore()
                    kl_stop = 1
                    self._adapt_lr(kl)
                    break
                if undo is not None:
                    undo.save()
                torch.nn.utils.clip_grad_norm_(self.params, ppo.max_grad_norm)
                self.optim.step()
                stepped = True
                self._adapt_lr(kl)
                for key in METRICS:
                    if key in parts[0][1].keys():
                        sums[key] = sums.get(key, 0.0) + sum(w * float(o[key].detach()) for w, o in parts)
                count += 1
            if kl_stop:
                break
        if undo is not None and stepped and not kl_stop:                      # the final step is checked too
            with torch.no_grad():
                kl = policy_kl([(1.0, loss_on(perm[:ppo.chunk]))])
            kl_max = max(kl_max, kl)
            if kl > ppo.max_kl:
                undo.restore()
                kl_stop = 1
        self.optim.zero_grad(set_to_none=True)
        means = {k: v / max(count, 1) for k, v in sums.items()}
        terms = {f"rew_{k}": v for k, v in self.base_env.pop_reward_terms().items()}   # local collector's env only
        terms |= self.level_metrics()                                     # each tile kind's mean curriculum level
        sched = self.loss.end_of_iteration(recon_p=means.get("recon_p"), recon_e=means.get("recon_e"),
                                           returns=stats.pop("_returns"))
        self.base_env.set_reward_weights(self.curriculum.step())
        return stats | means | sched | terms | {"lr": self.lr, "skipped_updates": skipped, "kl_max": kl_max,
                                                "kl_stop": kl_stop}

    def _adapt_lr(self, kl: float) -> None:
        """rsl_rl's KL-adaptive step size: lr / 1.5 above 2 x desired KL, x 1.5 below half of it."""
        d = self.cfg.ppo.desired_kl
        if d <= 0 or not math.isfinite(kl):
            return
        if kl > 2.0 * d:
            self.lr = max(1e-5, self.lr / 1.5)
        elif kl < 0.5 * d:
            self.lr = min(1e-2, self.lr * 1.5)
        for group in self.optim.param_groups:
            group["lr"] = self.lr

    def _rollout_stats(self, batch: TensorDictBase) -> dict:
        """Per-iteration diagnostics from the rollout [N, T]; episode returns feed AdaBoot (Eq. 7)."""
        nxt = cast(TensorDictBase, batch["next"]).select(
            "reward", "done", "terminated", layout.COMMAND_KEY, layout.BASE_LIN_VEL, keys.INFO).cpu()   # on the CPU
        reward = nxt["reward"][..., 0]                                        # [N, T]
        done = nxt["done"][..., 0]
        finished, lengths = [], []
        for t in range(reward.shape[1]):
            self.running_return += reward[:, t]
            self.running_length += 1
            d = done[:, t]
            if d.any():
                finished.append(self.running_return[d].clone())
                lengths.append(self.running_length[d].clone())
                self.running_return[d] = 0.0
                self.running_length[d] = 0.0
        returns = torch.cat(finished) if finished else None
        cmd = cast(Tensor, nxt[layout.COMMAND_KEY])[..., :2]                  # [N, T, 2]
        vel = cast(Tensor, nxt[layout.BASE_LIN_VEL])[..., :2]
        falls = (nxt["terminated"][..., 0]).float().sum()
        return {
            "reward_per_step": float(reward.mean()),
            "episode_return": float(returns.mean()) if returns is not None else float("nan"),
            "episode_length": float(torch.cat(lengths).mean()) if lengths else float("nan"),
            "track_err_xy": float((cmd - vel).norm(dim=-1).mean()),
            "terrain_level": float(nxt[keys.INFO, "terrain_level"].mean()),
            "falls": float(falls),
            "nonfinite_resets": float(nxt[keys.INFO, "nonfinite_resets"][:, -1].sum()),
            # share of robots that ever had more terrain boxes in reach than box slots (should stay 0)
            "box_overflow": float((nxt[keys.INFO, "box_overflow"][:, -1] > 0).float().mean()),
            # share of the joint actions of the rollout clamped by env.action_clip (~1e-5 in a healthy run)
            "action_clipped": float(nxt[keys.INFO, "action_clipped"].mean()),
            # the policy's exploration std, mean over robots, steps and joints (entropy = sum log std + const)
            "action_std": float(batch[keys.SCALE].mean()) if keys.SCALE in batch.keys() else float("nan"),
            "_returns": returns,
        }

    # ------------------------------------------------------------------------------------------------ logging
    def _log(self, row: dict[str, float]) -> None:
        path = self.out / "metrics.csv"
        new = not path.exists()
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self._fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: row.get(k, float("nan")) for k in self._fields})
        for logger in self._loggers:
            for k, v in row.items():
                if isinstance(v, float | int) and math.isfinite(float(v)):
                    logger.log_scalar(k, float(v), step=self.iteration)


def summary(trainer: Trainer, rows: list[dict[str, float]]) -> str:
    """One line for the end of a recipe's training call: where the run stands, or why it did nothing."""
    ck = trainer.out / "checkpoint.pt"
    if not rows:
        return (f"{ck}: already at iteration {trainer.iteration} of {trainer.cfg.iterations}, nothing to train; raise "
                "--iterations to continue")
    last = rows[-1]
    return (f"iteration {int(last['iteration'])}, {int(last['frames'])} frames, {last['wall_s'] / 60:.1f} min: "
            f"reward/step {last['reward_per_step']:.4f}, xy tracking error {last['track_err_xy']:.3f} m/s, "
            f"terrain level {last['terrain_level']:.2f}; checkpoint {ck}")

