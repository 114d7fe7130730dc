"""Captured inference steps: one compiled or CUDA-graph callable per groups-ran pattern.

    engine = InferenceEngine(policy, [1, 2, 4, 8, 16], capture="graphs")   # or "compile"; "none" = eager

The eager engine keeps a dict of tensors that every step rebinds. A capture needs them at fixed
addresses: `CapturedSteps` keeps one buffer per state key (shapes and dtypes from the engine's
first step, which runs eagerly with every group due), and the step of a pattern reads the inputs
and the cached units from those buffers and copies what it recomputes back into them. The
[1, 2, 4, 8, 16] cycle has 5 patterns ([0..4], [0], [0, 1], [0, 1, 2], [0, 1, 2, 3]): 5 callables.
  - compile: `torch.compile` (default mode, inductor) of the pattern's step; CPU and GPU.
  - graphs:  one `torch.cuda.CUDAGraph` per pattern, recorded after warm-up on a side stream and
             replayed at every step of that pattern: one launch for the step's hundreds of kernels.
A pattern's step reads from the buffers only units it does not recompute, so running it again on
the same inputs gives the same result: it is warmed up and captured at its first use, in place.
"""
from __future__ import annotations

from functools import partial
from typing import Callable

import torch

from unifs.config import SpecError
from unifs.config.schema import CAPTURES

from .inputs import Observation
from .policy import State, UniFSPolicy

GRAPH_WARMUP = 2  # eager runs on a side stream before recording (cuBLAS handles, lazy inits)


def check_capture(capture: str, device: torch.device) -> str:
    """`capture` if known and possible on `device` (SpecError naming eval.capture otherwise)."""
    if capture not in CAPTURES:
        raise SpecError(f"eval.capture={capture!r}: expected one of {', '.join(CAPTURES)}", "eval.capture")
    if capture == "graphs" and device.type != "cuda":
        raise SpecError(f"eval.capture=graphs needs a CUDA device, the policy is on {device}", "eval.capture")
    return capture


def pattern_step(policy: UniFSPolicy, due: tuple[int, ...], state: State, chunk: torch.Tensor) -> None:
    """One step of the groups in `due`, in place: units of other groups are read from `state`, the
    recomputed ones are copied back into it, and the decoded chunk (T, D) into `chunk`."""
    fresh: State = {}

    def keep(unit, key: str, h: torch.Tensor) -> torch.Tensor:
        fresh[key] = h
        return h

    view = policy.run(dict(state), due=lambda unit: unit.group in due, after=keep)
    for key, h in fresh.items():
        state[key].copy_(h)
    chunk.copy_(policy.expert.decode(view[f"expert.{len(policy.expert.blocks) - 1}"])[0])


def record_graph(run: Callable[[], None]) -> Callable[[], None]:
    """`run` recorded into a CUDA graph (after warm-up on a side stream, as torch.cuda.graphs
    asks); returns the replay."""
    side = torch.cuda.Stream()
    side.wait_stream(torch.cuda.current_stream())
    with torch.cuda.stream(side):
        for _ in range(GRAPH_WARMUP):
            run()
    torch.cuda.current_stream().wait_stream(side)
    graph = torch.cuda.CUDAGraph()
    with torch.cuda.graph(graph):
        run()
    return graph.replay


class CapturedSteps:
    """The engine's steps over static buffers, one captured callable per groups-ran pattern."""

    def __init__(self, policy: UniFSPolicy, capture: str):
        self.policy = policy
        self.capture = check_capture(capture, policy.device)
        self.state: State = {}  # static buffers; empty until `adopt`
        self.chunk = torch.empty(0)
        self.steps: dict[tuple[int, ...], Callable[[], None]] = {}

    @property
    def ready(self) -> bool:
        return bool(self.state)

    def adopt(self, cache: State, chunk: torch.Tensor) -> None:
        """Copies of an eager step's state with every group due (and its chunk) become the buffers."""
        self.state = {key: value.clone() for key, value in cache.items()}
        self.chunk = chunk.clone()
        self.steps.clear()

    def step(self, obs: Observation, groups: list[int]) -> torch.Tensor:
        """Load `obs` into the input buffers, run the pattern's callable; the chunk (T, D) on the device."""
        for key, value in obs.flat().items():  # host -> device into the fixed addresses
            if value.shape != self.state[key].shape:
                raise ValueError(f"captured steps take {key} of shape {tuple(self.state[key].shape[1:])}, "
                                 f"got {tuple(value.shape[1:])}: shapes are fixed by the first step")
            self.state[key].copy_(value)
        due = tuple(groups)
        if due not in self.steps:
            self.steps[due] = self._capture(due)
        self.steps[due]()
        return self.chunk.clone()  # the buffer is overwritten by the next step

    def _capture(self, due: tuple[int, ...]) -> Callable[[], None]:
        if self.capture == "compile":
            compiled = torch.compile(pattern_step)
            return partial(compiled, self.policy, due, self.state, self.chunk)
        return record_graph(partial(pattern_step, self.policy, due, self.state, self.chunk))
