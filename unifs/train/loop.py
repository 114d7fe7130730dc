"""The training loop: temporal batches, FFR (inside the policy), MLS, AdamW, checkpoints, resume."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from unifs.atomic import atomic_write_json
from unifs.config import Spec
from unifs.errors import RunFailed
from unifs.machine import machine
from unifs.run_dirs import CHECKPOINT, TRAIN_LOG, TRAINED, snapshot_path, training_lock
from unifs.signals import StopRequest, sigterm_interrupts
from unifs.train.batches import TrainingData
from unifs.train.checkpoint import load_checkpoint, restore_rng_states, save_checkpoint, seed_everything
from unifs.train.distributed import World, any_across, barrier, init_world, mean_across
from unifs.train.ema import WeightAverage
from unifs.train.log import TrainLog
from unifs.train.lr import lr_factor


class NonFiniteLoss(RunFailed):
    """The loss became NaN or inf; the last good checkpoint is kept."""


class LossOf(nn.Module):
    """Makes `policy.loss` the forward of a module, so DDP can wrap it."""

    def __init__(self, policy: nn.Module, sparse_ffr: bool):
        super().__init__()
        self.policy, self.sparse_ffr = policy, sparse_ffr

    def forward(self, obs, targets, intervals: list[int], phase: int = 0, grasp=None, grasp_counted=None,
                grasp_boost: float = 1.0):
        return self.policy.loss(obs, targets, intervals, sparse=self.sparse_ffr, phase=phase, grasp=grasp,
                                grasp_counted=grasp_counted, grasp_boost=grasp_boost)


def ffr_phase(spec: Spec, step: int, intervals: list[int]) -> int:
    """The FFR block phase of optimizer step `step` (train.ffr_phase): 0, or drawn from (seed, step)
    alone, so every process draws the same one and a resumed run the same as an unbroken one."""
    if spec.train.ffr_phase == "zero" or max(intervals) == 1:
        return 0
    return int(np.random.default_rng([spec.train.seed, step]).integers(max(intervals)))


def grasp_boost_at(spec: Spec, step: int) -> float:
    """The factor on the grasp loss's weight at optimizer step `step` (train.grasp_aux_boost)."""
    return spec.train.grasp_aux_boost if step < spec.train.grasp_aux_boost_steps else 1.0


def build_optimizer(policy: nn.Module, spec: Spec) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LambdaLR]:
    decay = [p for p in policy.parameters() if p.requires_grad and p.ndim >= 2]
    no_decay = [p for p in policy.parameters() if p.requires_grad and p.ndim < 2]
    groups = [{"params": decay, "weight_decay": spec.train.weight_decay}, {"params": no_decay, "weight_decay": 0.0}]
    opt = torch.optim.AdamW(groups, lr=spec.train.lr, foreach=True)  # one kernel per op over all tensors: faster on CPU too
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda step: lr_factor(step, spec.train))
    return opt, sched


def train(spec: Spec, run_dir: Path, world: World | None = None) -> int:
    """Train until spec.train.steps, resuming from run_dir/checkpoint.pt if present. Returns the final step.
    Ctrl-C and SIGTERM save a checkpoint, then raise KeyboardInterrupt; during the steps they take
    effect after the running step (on every process at the same step)."""
    world = world or init_world(spec.train.device)
    if not world.is_main:
        return train_unlocked(spec, run_dir, world)
    with training_lock(run_dir), sigterm_interrupts():
        return train_unlocked(spec, run_dir, world)


def train_unlocked(spec: Spec, run_dir: Path, world: World) -> int:
    from unifs.model import build_policy  # the model is imported only where it is trained

    seed_everything(spec.train.seed)
    policy = build_policy(spec).to(world.device)
    data = TrainingData(spec, run_dir, world, policy.tokenize)
    opt, sched = build_optimizer(policy, spec)
    ema = WeightAverage(policy, spec.train.ema_decay) if spec.train.ema_decay > 0 else None
    step, seconds_before, trained_on = resume(run_dir / CHECKPOINT, policy, opt, sched, data, world, ema)
    machines = trained_on.get("machines", [])
    if (here := machine()) not in machines:  # a resumed run lists every machine it trained on
        machines.append(here)
    if world.is_main:
        refuse_other_demos(trained_on.get("demos", {}), data.demo_digests, run_dir)
    demos = data.demo_digests
    module: nn.Module = LossOf(policy, spec.train.ffr == "sparse")
    if world.size > 1:
        module = nn.parallel.DistributedDataParallel(module, device_ids=[world.device.index] if world.device.type == "cuda" else None)
    log = TrainLog(run_dir / TRAIN_LOG, step, spec.train.tensorboard) if world.is_main else None

    started = time.perf_counter()

    def train_seconds() -> float:  # over all processes that trained this run, resumes included
        return seconds_before + time.perf_counter() - started

    def save() -> None:
        if world.is_main:
            extra = {"ema": ema.state_dict()} if ema else {}
            save_checkpoint(run_dir / CHECKPOINT, model=policy.state_dict(), optimizer=opt.state_dict(),
                            scheduler=sched.state_dict(), step=step, sampler=data.state_dict(),
                            train_seconds=train_seconds(), machines=machines, demos=demos, **extra)

    def snapshot() -> None:
        if world.is_main:
            weights = {"ema": ema.state_dict()} if ema else {"model": policy.state_dict()}
            save_checkpoint(snapshot_path(run_dir, step), step=step, train_seconds=train_seconds(), **weights)

    bar = tqdm(total=spec.train.steps, initial=step, desc=f"train {run_dir.name}", disable=not world.is_main, dynamic_ncols=True)
    try:
        with StopRequest() as stop:  # Ctrl-C and SIGTERM stop the loop between two steps
            while step < spec.train.steps:
                if any_across(world, stop.asked):  # every process stops at the same step
                    raise KeyboardInterrupt("stop asked")
                t0 = time.perf_counter()
                intervals = spec.training_intervals(step)
                loss, levels = train_step(module, opt, sched, data, intervals, ffr_phase(spec, step, intervals),
                                          grasp_boost_at(spec, step), spec, world)
                step += 1
                if ema:
                    ema.update(policy, step)
                dt = time.perf_counter() - t0
                bar.update(1)
                bar.set_postfix(loss=f"{loss:.4f}")
                if log and (step % spec.train.log_every == 0 or step == spec.train.steps):
                    log.write({"step": step, "loss": loss, **levels, "lr": sched.get_last_lr()[0],
                               "step_s": dt, "samples_per_s": data.global_batch_size / dt})
                if spec.train.snapshot_every and (step % spec.train.snapshot_every == 0 or step == spec.train.steps):
                    snapshot()
                if step % spec.train.checkpoint_every == 0 or step == spec.train.steps:
                    save()
                    barrier(world)
    except KeyboardInterrupt:
        save()
        if world.is_main:  # the one that saved
            bar.write(f"interrupted: checkpoint saved at step {step} in {run_dir}; run the same command to resume",
                      file=sys.stderr)
        raise
    finally:
        bar.close()
        if log:
            log.close()
    if world.is_main:
        atomic_write_json(run_dir / TRAINED, {"step": step, "seconds_this_process": round(time.perf_counter() - started, 1),
                                              "train_seconds": round(train_seconds(), 1), "machines": machines,
                                              "demos": demos})
    return step


def train_step(module, opt, sched, data: "TrainingData", intervals: list[int], phase: int, grasp_boost: float,
               spec: Spec, world: World) -> tuple[float, dict[str, float]]:
    batch = data.next_batch()
    with torch.autocast("cuda", dtype=torch.bfloat16, enabled=world.device.type == "cuda"):  # fp32 on CPU: faster there
        loss, levels = module(batch.obs, batch.actions, intervals, phase, batch.grasp, batch.grasp_counted, grasp_boost)
    # the mean over processes is non-finite wherever one process's loss is: all of them stop together
    # (a process that stopped alone would leave the others waiting in the gradient all-reduce)
    loss_value = mean_across(world, loss.detach()).item()
    if not math.isfinite(loss_value):
        where = "" if world.size == 1 else f" (mean over {world.size} processes; this one's: {loss.item()})"
        raise NonFiniteLoss(f"loss is {loss_value} at step {sched.last_epoch + 1}{where}; the last good checkpoint is kept")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    if spec.train.grad_clip > 0:
        nn.utils.clip_grad_norm_(module.parameters(), spec.train.grad_clip)
    opt.step()
    sched.step()
    return loss_value, {k: mean_across(world, v.detach()).item() for k, v in levels.items()}


def resume(path: Path, policy, opt, sched, data: "TrainingData", world: World,
           ema: WeightAverage | None) -> tuple[int, float, dict]:
    """(step, training seconds so far, what it trained on: "machines" and "demos") of the checkpoint at
    `path`, loaded into the objects; (0, 0, {}) if none. A checkpoint older than a record lacks its key."""
    if not path.is_file():
        return 0, 0.0, {}
    ckpt = load_checkpoint(path, world.device)
    policy.load_state_dict(ckpt["model"])
    opt.load_state_dict(ckpt["optimizer"])
    sched.load_state_dict(ckpt["scheduler"])
    data.load_state_dict(ckpt["sampler"])
    if ema:
        ema.load_state_dict(ckpt["ema"])
    restore_rng_states(ckpt["rng"])
    trained_on = {key: ckpt[key] for key in ("machines", "demos") if key in ckpt}
    return int(ckpt["step"]), float(ckpt.get("train_seconds", 0.0)), trained_on


def refuse_other_demos(before: dict[str, str], now: dict[str, str], run_dir: Path) -> None:
    """A resumed run must read the demos its checkpoint was trained on (a file collected again, or on
    another machine, can differ); `before` is empty for a fresh run or a checkpoint older than the record."""
    if not before:
        return
    changed = [f"{path} (content digest {before.get(path, 'none')} then, {now.get(path, 'none')} now)"
               for path in sorted(set(before) | set(now)) if before.get(path) != now.get(path)]
    if changed:
        raise RunFailed(f"{run_dir / CHECKPOINT} was trained on other demos: {'; '.join(changed)}. Put those files "
                        f"back to resume, or delete the checkpoint to train from step 0 on these")
