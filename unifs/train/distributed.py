"""torchrun / DDP plumbing: gloo on CPU, nccl on GPU; one process without torchrun."""
from __future__ import annotations

import gc
import os
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator

import torch
import torch.distributed as dist

from unifs.device import pick_device
from unifs.errors import SpecError
from unifs.torchrun import under_torchrun


@dataclass(frozen=True)
class World:
    rank: int
    size: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_world(device_name: str) -> World:
    """Join the torchrun process group when launched by torchrun, else a world of one."""
    device = pick_device(device_name)
    if not under_torchrun():
        return World(0, 1, device)
    local_rank = int(os.environ.get("LOCAL_RANK", 0))
    if device.type == "cuda":
        if local_rank >= torch.cuda.device_count():
            raise SpecError(f"{os.environ.get('LOCAL_WORLD_SIZE', local_rank + 1)} training processes on this node, but it has "
                            f"{torch.cuda.device_count()} GPUs: set train.processes (or --nproc_per_node) to the GPU "
                            "count, or train.device=cpu", "train.processes")
        torch.cuda.set_device(local_rank)
        device = torch.device("cuda", local_rank)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return World(dist.get_rank(), dist.get_world_size(), device)


@contextmanager
def joined_world(device_name: str) -> Iterator[World]:
    """`init_world`, then leave the process group however the block ends. A failed run's exception keeps its frames
    (DDP, the step's graph) alive until interpreter shutdown, where freeing them beside gloo's threads could abort
    the process (SIGABRT, "terminate called without an active exception") instead of exiting 1."""
    world = init_world(device_name)
    try:
        yield world
    except BaseException as err:
        traceback.clear_frames(err.__traceback__)
        gc.collect()
        raise
    finally:
        if dist.is_initialized():
            dist.destroy_process_group()


def mean_across(world: World, value: torch.Tensor) -> torch.Tensor:
    if world.size > 1:
        value = value.detach().clone()
        dist.all_reduce(value)
        value /= world.size
    return value


def any_across(world: World, flag: bool) -> bool:
    """True on every process when `flag` is true on any."""
    if world.size == 1:
        return flag
    value = torch.tensor([float(flag)], device=world.device)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item())


def barrier(world: World) -> None:
    if world.size > 1:
        dist.barrier()


def from_main(world: World, obj):
    """The main process's value of `obj`, on every process."""
    if world.size == 1:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=0)
    return box[0]

