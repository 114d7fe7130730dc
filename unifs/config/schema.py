"""The experiment spec: one typed dataclass per top-level section.

Every field has a default and a one-line doc (`knob`). Fields declared with `training=False`
do not enter the training hash: changing them reuses an already trained run.
"""
from __future__ import annotations

from dataclasses import dataclass

from unifs.errors import SpecError

from .fields import knob, section
from .model_schema import ModelConfig
from .task_schema import CollectConfig, DataConfig, TaskConfig


@dataclass
class ScheduleConfig:
    """Update intervals of the K frequency groups, fastest first (training schedule)."""

    name: str = knob("ratio_16x", "label of the schedule", training=False)
    intervals: list[int] = knob([1, 2, 4, 8, 16], "update interval of each group; each divides the next")


@dataclass
class ComponentsConfig:
    """The three UniFS components (paper Table 3 rows)."""

    fsa: bool = knob(True, "fast-to-slow architecture: cache slow groups; off = every interval 1, no FFR")
    lvi: bool = knob(True, "latent vector inversion: deepest latents feed the first expert blocks")
    mls: bool = knob(True, "multi-level supervision: loss on every expert group, averaged")
    mls_weight: float = knob(1.0, "MLS: weight of each earlier expert group's loss against the last group's (1 = the "
                             "mean over groups; beyond the paper)", neutral=1.0)


@dataclass
class TrainConfig:
    """Optimisation."""

    steps: int = knob(8000, "optimizer steps (the CPU default: UniFS about 28 min on 2 cores, docs/benchmarks.md)")
    trajectories_per_batch: int = knob(2, "trajectories per global batch (batch = this x data.samples_per_traj)")
    lr: float = knob(3.0e-4, "peak learning rate (AdamW)")
    lr_schedule: str = knob("cosine", "cosine (warm-up then cosine to lr_min) | constant")
    lr_min: float = knob(1.0e-5, "final learning rate of the cosine schedule")
    warmup_steps: int = knob(100, "linear warm-up steps")
    interval1_steps: int = knob(
        0, "the first N optimizer steps train every group at every position (all intervals 1, no FFR: each "
        "group sees all B x K' samples), then FFR with the training intervals; 0 = FFR from the first step",
        neutral=0,
    )
    ffr_phase: str = knob(
        "zero", "zero: FFR blocks start at positions 0, n, 2n of each temporal batch (the paper) | sampled (beyond "
        "the paper): each step draws one phase p in [0, slowest interval) and blocks start at 0 and where "
        "(t + p) % n == 0, so a slow group gets gradient at more, and other, positions (unifs/model/ffr.py)",
        neutral="zero",
    )
    weight_decay: float = knob(0.01, "AdamW weight decay")
    grad_clip: float = knob(1.0, "max global gradient norm; 0 = off")
    ffr: str = knob(
        "sparse", "sparse: run each cached layer only at its block starts and copy the result over the block "
        "(same loss and gradients as dense, fewer FLOPs) | dense: Algorithm 2 as written, every layer at every "
        "position, then replace", training=False,
    )
    ema_decay: float = knob(
        0.999, "exponential moving average of the weights, evaluated instead of the raw ones; decay per "
        "step, warmed up as min(ema_decay, (1 + step) / (10 + step)); 0 = off (evaluate the raw weights)",
    )
    grasp_aux_weight: float = knob(
        0.0, "weight of an auxiliary L1 loss: from every frame, a linear head on the last expert block's chunk "
        "latent (mean over the chunk) predicts the trajectory's grasp point, where its gripper first closes "
        "(unifs/data/grasp.py), against the action loss; 0 = off, no head", neutral=0.0,
    )
    grasp_aux_frames: int = knob(
        0, "the grasp loss counts at each trajectory's first this many steps only, before the arm's motion shows "
        "where it goes (in one scene, only the instruction tells it there); 0 = at every step", neutral=0,
    )
    grasp_aux_boost: float = knob(
        1.0, "the grasp loss's weight is train.grasp_aux_weight times this during the first "
        "train.grasp_aux_boost_steps optimizer steps, then train.grasp_aux_weight (an early push to bind the "
        "instruction; beyond the paper); 1 = no boost", neutral=1.0,
    )
    grasp_aux_boost_steps: int = knob(0, "optimizer steps that train.grasp_aux_boost lasts; 0 = none", neutral=0)
    seed: int = knob(0, "seed of python, numpy and torch")
    device: str = knob("auto", "auto | cpu | cuda", training=False)
    processes: int = knob(
        1, "training processes (data parallel, under torchrun): one per GPU, or one per core on a CPU (gloo); the "
        "global batch stays the same", training=False)
    debug: bool = knob(False, "smoke mode: a few steps on tiny data")
    log_every: int = knob(25, "steps between log rows", training=False)
    checkpoint_every: int = knob(250, "steps between checkpoints", training=False)
    snapshot_every: int = knob(
        0, "steps between kept copies of the evaluation weights (snapshots/step_NNNNNN.pt), for a learning "
        "curve; 0 = none", training=False,
    )
    tensorboard: bool = knob(
        False, "also write TensorBoard events into the run directory: loss, learning rate and samples/s at every "
        "log row, and the success rate of each snapshot python -m unifs.evaluate.snapshots evaluates "
        "(needs the tensorboard package: pip install -e '.[tensorboard]')", training=False,
    )


CAPTURES = ("none", "compile", "graphs")  # eval.capture; unifs/model/capture.py runs them
REFRESH_MODES = ("fixed", "drift", "random")  # eval.refresh; unifs/model/refresh.py runs them
DELAY_MODES = ("none", "measured", "model")  # eval.delay; unifs/evaluate/delay.py runs them


@dataclass
class EvalConfig:
    """Closed-loop evaluation (never part of the training hash)."""

    episodes: int = knob(50, "episodes; a suite's episode i plays task i % n_tasks (LIBERO: from initial state "
                             "(i // 10) % 50; 500 = all); per instruction in python -m unifs.evaluate.instructions",
                         training=False)
    seed: int = knob(1000, "episode i uses seed + i, identical for every spec", training=False)
    exec_horizon: int = knob(8, "env steps each chunk is executed open-loop", training=False)
    max_steps: int = knob(0, "env steps per episode; 0 = task.horizon", training=False)
    schedule: str = knob("", "named inference schedule (experiments/schedule/NAME.yaml); empty = training schedule", training=False)
    intervals: list[int] = knob([], "inference intervals; filled from `schedule`, or set directly", training=False)
    workers: int = knob(1, "parallel worker processes, one env each", training=False)
    videos: int = knob(0, "mp4 videos of the first N episodes", training=False)
    label: str = knob("", "eval output folder name; empty = derived from schedule, exec_horizon and weights", training=False)
    weights: str = knob(
        "", "weights file to evaluate, relative to the run directory (e.g. snapshots/step_001000.pt); "
        "empty = checkpoint.pt", training=False,
    )
    capture: str = knob(
        "none", "none: eager steps | compile: torch.compile each groups-ran pattern (CPU or GPU; equals eager "
        "within 1e-5 in fp32 on a CPU) | graphs: one CUDA graph per pattern (GPU) (unifs/model/capture.py)",
        training=False,
    )
    untrained: bool = knob(
        False, "evaluate randomly initialised weights (seeded by train.seed) with an identity action normaliser "
        "instead of a trained run: a wiring check; `python -m unifs.evaluate SPEC.yaml` sets it", training=False,
    )
    # refresh modes (docs/method.md, "Drift-triggered refresh"); each knob at its neutral value is what ran before it
    refresh: str = knob(
        "fixed", "which groups run at a step: fixed (the schedule's intervals) | drift (group k >= 1 refreshes when "
        "the drift of its input since its last refresh reaches eval.drift_thresholds[k], or eval.max_intervals[k] "
        "steps have passed) | random (with probability eval.refresh_probs[k]; a control for drift) "
        "(unifs/model/refresh.py)", training=False, neutral="fixed",
    )
    drift_thresholds: list[float] = knob(
        [], "drift: one threshold per group on 1 - cos (mean over tokens) of the group's input since its last "
        "refresh; group 0's entry must be 0 (it runs every step); .inf = never by drift", training=False, neutral=[],
    )
    max_intervals: list[int] = knob(
        [], "drift, random: a group refreshes at the latest this many steps after its last refresh, one per group, "
        "non-decreasing, group 0's = 1; empty = no maximum", training=False, neutral=[],
    )
    refresh_probs: list[float] = knob(
        [], "random: per group, the probability that it refreshes at a step where the next faster group refreshed "
        "and no maximum interval forced it; group 0's entry must be 1", training=False, neutral=[],
    )
    refresh_seed: int = knob(0, "random: seed of the draws (with each episode's seed)", training=False, neutral=0)
    # latency-aware evaluation (unifs/evaluate/delay.py); none is what ran before it
    delay: str = knob(
        "none", "none: the world waits for each prediction | measured: it steps on at task.control_freq for "
        "ceil(latency / control period) steps of the step's measured latency, running the previous chunk's "
        "remaining actions, then a hold | model: the same with the latency eval.group_ms gives",
        training=False, neutral="none",
    )
    group_ms: list[float] = knob(
        [], "delay=model: milliseconds each group costs when it runs, one per group; a step's latency is the sum "
        "over the groups that ran (every group without FSA)", training=False, neutral=[],
    )


@dataclass
class RunConfig:
    """Where results go (never part of the training hash)."""

    dir: str = knob("", "run directory; empty = runs/<training hash> (shared by every command and sweep)", training=False)
    name: str = knob("", "a label saved with the run; empty = the experiment file's stem (not part of the directory name)",
                     training=False)


@dataclass
class Spec:
    """A complete, resolved experiment."""

    model: ModelConfig = section(ModelConfig, "the policy")
    task: TaskConfig = section(TaskConfig, "the simulated task")
    schedule: ScheduleConfig = section(ScheduleConfig, "training schedule of group intervals")
    components: ComponentsConfig = section(ComponentsConfig, "FSA / LVI / MLS switches")
    data: DataConfig = section(DataConfig, "demonstrations and sampler")
    collect: CollectConfig = section(CollectConfig, "demo collection")
    train: TrainConfig = section(TrainConfig, "optimisation")
    eval: EvalConfig = section(EvalConfig, "evaluation", training=False)
    run: RunConfig = section(RunConfig, "output location", training=False)

    def validate(self) -> None:
        self.model.validate("model")
        check_intervals(self.schedule.intervals, "schedule.intervals", self.model.num_groups())
        if self.eval.intervals:
            check_intervals(self.eval.intervals, "eval.intervals", self.model.num_groups())
        choices = {"lr_schedule": ("cosine", "constant"), "ffr": ("sparse", "dense"), "ffr_phase": ("zero", "sampled"),
                   "device": ("auto", "cpu", "cuda")}
        for key, valid in choices.items():
            if getattr(self.train, key) not in valid:
                raise SpecError(f"train.{key}={getattr(self.train, key)!r}: expected one of {', '.join(valid)}", f"train.{key}")
        if self.eval.capture not in CAPTURES:  # unifs/model/capture.py checks the same names, and the device
            raise SpecError(f"eval.capture={self.eval.capture!r}: expected one of {', '.join(CAPTURES)}", "eval.capture")
        check_refresh(self.eval, self.model.num_groups(), self.components.fsa)
        check_delay(self.eval, self.model.num_groups())
        if self.task.render_quality not in ("fast", "full"):
            raise SpecError(f"task.render_quality={self.task.render_quality!r}: expected fast or full", "task.render_quality")
        if not 0 <= self.train.interval1_steps <= self.train.steps:
            raise SpecError(f"train.interval1_steps={self.train.interval1_steps}: must be in [0, train.steps="
                            f"{self.train.steps}]", "train.interval1_steps")
        positive = {"train.steps": self.train.steps, "train.trajectories_per_batch": self.train.trajectories_per_batch,
                    "data.samples_per_traj": self.data.samples_per_traj, "data.window": self.data.window,
                    "eval.exec_horizon": self.eval.exec_horizon, "model.chunk_size": self.model.chunk_size,
                    "train.processes": self.train.processes}
        for key, value in positive.items():
            if value < 1:
                raise SpecError(f"{key}={value}: must be >= 1", key)
        if self.train.trajectories_per_batch % self.train.processes:
            raise SpecError(f"train.trajectories_per_batch={self.train.trajectories_per_batch} does not split evenly over "
                            f"train.processes={self.train.processes}; use a multiple of it", "train.trajectories_per_batch")
        if self.data.task_sampling not in ("demos", "balanced"):
            raise SpecError(f"data.task_sampling={self.data.task_sampling!r}: expected demos or balanced",
                            "data.task_sampling")
        demo_sources = [k for k in ("path", "paths", "folder") if getattr(self.data, k)]
        if len(demo_sources) > 1:
            raise SpecError(f"data.{demo_sources[0]} and data.{demo_sources[1]} are both set; the demos come from one of "
                            "data.path (one file), data.paths (a list of files) or data.folder (a suite's folder)",
                            f"data.{demo_sources[1]}")
        if self.collect.out and (self.data.paths or self.data.folder):
            raise SpecError(f"collect.out={self.collect.out!r} names one file, but the demos are several "
                            f"(data.{demo_sources[0]}); a suite collects one file per task into data.folder",
                            "collect.out")
        if self.data.path and self.collect.out and self.data.path != self.collect.out:
            raise SpecError(f"data.path={self.data.path!r} and collect.out={self.collect.out!r} name different files; "
                            "demos are collected into and trained from one file: set only one", "collect.out")
        if self.collect.detour_steps < 0:
            raise SpecError(f"collect.detour_steps={self.collect.detour_steps}: must be >= 0", "collect.detour_steps")
        if self.collect.grasp_steps < 0:
            raise SpecError(f"collect.grasp_steps={self.collect.grasp_steps}: must be >= 0 (0 = until the fingers stop)",
                            "collect.grasp_steps")
        if self.data.early_steps < 0 or not self.data.early_weight > 0:
            raise SpecError(f"data.early_steps={self.data.early_steps}, data.early_weight={self.data.early_weight}: "
                            "need early_steps >= 0 and early_weight > 0", "data.early_steps")
        if not 0 <= self.data.shift_pixels < self.task.camera_size // 2:
            raise SpecError(f"data.shift_pixels={self.data.shift_pixels}: must be in [0, task.camera_size / 2)", "data.shift_pixels")
        if self.components.mls_weight != 1.0 and not (self.components.mls and self.components.mls_weight > 0):
            raise SpecError(f"components.mls_weight={self.components.mls_weight}: must be > 0, and needs components.mls "
                            "(0 would be MLS off: set components.mls=false)", "components.mls_weight")
        if self.train.grasp_aux_frames < 0:
            raise SpecError(f"train.grasp_aux_frames={self.train.grasp_aux_frames}: must be >= 0 (0 = every step)",
                            "train.grasp_aux_frames")
        if not self.train.grasp_aux_boost >= 0:
            raise SpecError(f"train.grasp_aux_boost={self.train.grasp_aux_boost}: must be >= 0 (1 = no boost)",
                            "train.grasp_aux_boost")
        if self.train.grasp_aux_boost_steps < 0:
            raise SpecError(f"train.grasp_aux_boost_steps={self.train.grasp_aux_boost_steps}: must be >= 0 "
                            "(0 = no boost)", "train.grasp_aux_boost_steps")
        if self.train.grasp_aux_boost != 1.0 and not (self.train.grasp_aux_boost_steps > 0 and self.train.grasp_aux_weight > 0):
            raise SpecError(f"train.grasp_aux_boost={self.train.grasp_aux_boost} boosts nothing: it needs "
                            "train.grasp_aux_boost_steps > 0 and train.grasp_aux_weight > 0", "train.grasp_aux_boost")
        if self.train.grasp_aux_boost == 1.0 and self.train.grasp_aux_boost_steps > 0:
            raise SpecError(f"train.grasp_aux_boost_steps={self.train.grasp_aux_boost_steps} with train.grasp_aux_boost=1 "
                            "boosts nothing and would only change the training hash: set a boost other than 1, or "
                            "steps 0", "train.grasp_aux_boost_steps")
        if not self.train.grasp_aux_weight >= 0:
            raise SpecError(f"train.grasp_aux_weight={self.train.grasp_aux_weight}: must be >= 0 (0 = off)",
                            "train.grasp_aux_weight")
        if not 0.0 <= self.train.ema_decay < 1.0:
            raise SpecError(f"train.ema_decay={self.train.ema_decay}: must be in [0, 1)", "train.ema_decay")
        if self.eval.exec_horizon > self.model.chunk_size:
            raise SpecError(f"eval.exec_horizon={self.eval.exec_horizon} exceeds model.chunk_size={self.model.chunk_size}", "eval.exec_horizon")

    def apply_debug(self) -> None:
        """`train.debug=true`: a few steps on two demos (per task) of their own (idempotent)."""
        if not self.train.debug:
            return
        self.train.steps = min(self.train.steps, 4)
        self.train.warmup_steps = min(self.train.warmup_steps, 1)
        self.train.interval1_steps = min(self.train.interval1_steps, self.train.steps // 2)
        self.train.log_every, self.train.checkpoint_every = 1, 2
        self.collect.episodes = min(self.collect.episodes, 2)
        self.data.num_demos = min(self.data.num_demos, self.collect.episodes)  # 0 (all) stays 0
        self.eval.episodes = min(self.eval.episodes, 2)  # the demos: data/<task>-debug-<px>px(.hdf5) (unifs.collect)

    def inference_intervals(self) -> list[int]:
        """Intervals the inference engine uses: eval's if set, else training's (all 1 without FSA)."""
        if not self.components.fsa:
            return [1] * self.model.num_groups()
        return list(self.eval.intervals or self.schedule.intervals)

    def training_intervals(self, step: int | None = None) -> list[int]:
        """Intervals FFR uses in training (at optimizer step `step`, 0-based: all 1 during
        train.interval1_steps): all 1 without FSA."""
        if not self.components.fsa or (step is not None and step < self.train.interval1_steps):
            return [1] * self.model.num_groups()
        return list(self.schedule.intervals)


def check_intervals(intervals: list[int], key: str, num_groups: int) -> None:
    """Intervals must be positive, nested (each divides the next) and one per model group."""
    if len(intervals) != num_groups:
        raise SpecError(f"{key}={intervals} has {len(intervals)} entries but the model has {num_groups} groups", key)
    if any(n < 1 for n in intervals):
        raise SpecError(f"{key}={intervals}: intervals must be >= 1", key)
    for a, b in zip(intervals, intervals[1:]):
        if b % a:
            raise SpecError(
                f"{key}={intervals} is not nested: {a} does not divide {b} "
                "(each interval must divide the next, so every fresh group reads fresh input)",
                key,
            )


def check_delay(ev: EvalConfig, num_groups: int) -> None:
    """eval.delay with its latency model: a known mode; for model, one non-negative cost per group."""
    if ev.delay not in DELAY_MODES:
        raise SpecError(f"eval.delay={ev.delay!r}: expected one of {', '.join(DELAY_MODES)}", "eval.delay")
    if ev.delay != "model" and ev.group_ms:
        raise SpecError(f"eval.group_ms={ev.group_ms}: only eval.delay=model reads it; set eval.delay=model",
                        "eval.group_ms")
    if ev.delay == "model" and (len(ev.group_ms) != num_groups or any(not ms >= 0 for ms in ev.group_ms)):
        raise SpecError(f"eval.group_ms={ev.group_ms}: eval.delay=model needs one cost >= 0 (ms) per group "
                        f"({num_groups})", "eval.group_ms")


def check_refresh(ev: EvalConfig, num_groups: int, fsa: bool) -> None:
    """eval.refresh with its lists: a known mode, one entry per group, values in range."""
    def refuse(key: str, why: str) -> None:
        raise SpecError(f"eval.{key}={getattr(ev, key)!r}: {why}", f"eval.{key}")

    def per_group(key: str, required: bool) -> list:
        values = getattr(ev, key)
        if (values or required) and len(values) != num_groups:
            refuse(key, f"expected one entry per group ({num_groups}), got {len(values)}")
        return values

    if ev.refresh not in REFRESH_MODES:
        refuse("refresh", f"expected one of {', '.join(REFRESH_MODES)}")
    if ev.refresh == "fixed":
        for key in ("drift_thresholds", "max_intervals", "refresh_probs"):
            if getattr(ev, key):
                refuse(key, "only eval.refresh=drift or random reads it; set eval.refresh")
    else:
        if not fsa:
            refuse("refresh", "needs components.fsa=true (without FSA every group runs at every step)")
        if ev.schedule or ev.intervals:
            raise SpecError(f"eval.refresh={ev.refresh} decides which groups run; eval.schedule / eval.intervals set a "
                            "fixed schedule: leave them empty (eval.max_intervals bounds the intervals)", "eval.refresh")
        maxima = per_group("max_intervals", False)
        if maxima and (maxima[0] != 1 or any(n < 1 for n in maxima) or any(b < a for a, b in zip(maxima, maxima[1:]))):
            refuse("max_intervals", "group 0's must be 1, and each group's at least the faster group's")
        if ev.refresh == "drift":
            if ev.capture != "none":
                raise SpecError("eval.refresh=drift decides inside a step which groups run; eval.capture records whole "
                                "steps of known patterns: use eval.capture=none", "eval.capture")
            thresholds = per_group("drift_thresholds", True)
            if thresholds[0] != 0 or any(not v >= 0 for v in thresholds):  # `not >=` refuses NaN too
                refuse("drift_thresholds", "group 0's must be 0 (it runs every step), the others >= 0 (.inf = never)")
            if ev.refresh_probs:
                refuse("refresh_probs", "only eval.refresh=random reads it")
        else:
            probs = per_group("refresh_probs", True)
            if probs[0] != 1 or any(not 0 <= p <= 1 for p in probs):
                refuse("refresh_probs", "group 0's must be 1, the others in [0, 1]")
            if ev.drift_thresholds:
                refuse("drift_thresholds", "only eval.refresh=drift reads it")
