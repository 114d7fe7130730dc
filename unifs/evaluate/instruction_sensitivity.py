"""python -m unifs.evaluate.instruction_sensitivity RUN_DIR [overrides...] [--demos N] [--frames 0,4,8,12]

Does the policy's action depend on the instruction at all? A check without the simulator, in seconds:
on frames of the run's own training demos (the first N demos of every file, at the given frame
indices), the policy's first predicted action (its position part, normalised, every group computed
fresh) under each of the suite's instructions and under the empty one. It reports the mean absolute
difference

    instruction_spread   between two of the suite's instructions (mean over every pair)
    empty_spread         between a suite instruction and the empty one
    demo_spread          between the demos of two tasks at the same frame index of the same demo number:
                         what the instruction should change (meaningful where demo k of every file
                         starts from one scene, as in a collected lift_colors)

A policy that follows the instruction has an instruction_spread near the demo_spread; one that
ignores it has an instruction_spread near 0 while its empty_spread shows that the text path is
connected. With instruction FiLM, `film` says how far apart the instructions are where FiLM
reads them (see film_separation). `by_frame` splits it per frame index and adds, for task j's frame under task i's
instruction (i != j), the gap of the action to task i's demo action (`to_instruction`) and to task
j's (`to_frame`): a policy that reads the task off its own motion in the frame (behaviour cloning's
copycat) is near task j's action wherever the demos have already parted ways. A policy with a grasp head
(train.grasp_aux_weight) gets the same gaps for the head's grasp point (`grasp_*`, centred and scaled as in
unifs/data/grasp.py, by the statistics of the demos it trained on: `grasp_scaling`): does the head find the
named cube, or the one the arm already moves to? Writes
RUN_DIR/eval/<label>-sensitivity/sensitivity.json (with eval.weights, that snapshot's step in the
label), and prints the three numbers and each frame's.
"""
from __future__ import annotations

import itertools
import time
from collections import defaultdict
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from unifs.atomic import atomic_write_json
from unifs.cli import run_main, spec_parser
from unifs.collect import dataset_paths
from unifs.config import Spec, training_hash
from unifs.data.files import open_files
from unifs.data.grasp import GraspTargets
from unifs.errors import SpecError
from unifs.evaluate.eval_spec import load_eval_spec
from unifs.evaluate.runner import eval_label
from unifs.evaluate.weights import load_trained, weights_info
from unifs.model.inputs import Observation


def first_actions(policy, images: np.ndarray, proprio: np.ndarray,
                  text_ids: torch.Tensor) -> tuple[np.ndarray, np.ndarray | None]:
    """(len(text_ids), 3): the first action's position part of the last expert group, one frame, every text;
    and, for a policy with a grasp head (train.grasp_aux_weight), its (len(text_ids), 3) grasp points."""
    n = len(text_ids)
    obs = Observation(torch.from_numpy(images)[None, None].expand(n, 1, *images.shape),
                      torch.from_numpy(proprio)[None, None].expand(n, 1, -1), text_ids[:, None])
    with torch.no_grad():
        state = policy.train_state(obs, [1] * len(policy.intervals))
        actions = policy.decoded(state, (n, 1))[-1][:, 0, 0, :3].numpy()
        grasp = policy.grasp_prediction(state, (n, 1))[:, 0].numpy() if policy.grasp_head is not None else None
    return actions, grasp


def film_separation(policy, ids: torch.Tensor) -> dict | None:
    """With instruction FiLM, how the instructions (`ids`) differ where FiLM reads them: the mean cosine
    between two instructions' FiLM inputs, and per tower the mean norm of an instruction's scale (gamma)
    less the instructions' mean scale (`task_part`) against the mean scale's norm (`shared`)."""
    film = policy.film
    if film is None:
        return None
    with torch.no_grad():
        pooled = policy.film_pooled(ids)
        cosine = torch.nn.functional.cosine_similarity(pooled[:, None], pooled[None], dim=-1)
        pairs = cosine[torch.triu_indices(len(ids), len(ids), 1).unbind()]
        scale = {}
        for tower in film.maps:
            gamma = film.scale_shift(tower, pooled)[0]
            scale[tower] = {"task_part": round(float((gamma - gamma.mean(0)).norm(dim=-1).mean()), 4),
                            "shared": round(float(gamma.mean(0).norm()), 4)}
    return {"input_cosine": round(float(pairs.mean()), 4), "scale": scale}


def mean_pair_gap(rows: np.ndarray) -> float:
    """Mean |difference| over every pair of rows (and over the columns)."""
    return float(np.mean([np.abs(rows[i] - rows[j]).mean() for i, j in itertools.combinations(range(len(rows)), 2)]))


SPREADS = ("instruction_spread", "empty_spread", "demo_spread")
GAPS = (*SPREADS, "to_instruction", "to_frame")


def add_gaps(row: dict[str, list[float]], acts: np.ndarray, targets: np.ndarray, j: int, prefix: str = "") -> None:
    """Append one frame's gaps: `acts` (instructions + empty, 3) on task j's frame, `targets` (tasks, 3) the
    tasks' demo actions at that frame (prefix "grasp_": grasp points, the head's and the demos')."""
    row[f"{prefix}instruction_spread"].append(mean_pair_gap(acts[:-1]))
    row[f"{prefix}empty_spread"].append(float(np.abs(acts[:-1] - acts[-1]).mean()))
    for task in range(len(targets)):  # task j's frame under another task's instruction
        if task != j:
            row[f"{prefix}to_instruction"].append(float(np.abs(acts[task] - targets[task]).mean()))
            row[f"{prefix}to_frame"].append(float(np.abs(acts[task] - targets[j]).mean()))


def sensitivity(spec: Spec, run_dir: Path, demos: int, frames: list[int]) -> dict:
    policy, normalizer = load_trained(spec, run_dir, torch.device("cpu"))
    files = open_files(dataset_paths(spec), spec.task.cameras, spec.data.num_demos, 0)  # the demos it trained on
    try:
        texts = files.instructions
        if len(texts) < 2:
            raise SpecError(f"{run_dir}: trained on one instruction ({texts[0]!r}); the check compares a suite's "
                            "instructions (task=lift_colors, a LIBERO suite, or data.paths with several files)", "task.name")
        ids = policy.tokenize([*texts, ""])  # the suite's instructions, then the empty one
        per_file, actions = files.demos_per_file(), files.actions
        first = np.cumsum([0, *per_file[:-1]])
        grasps = GraspTargets.of(files) if policy.grasp_head is not None else None
        by_frame = {t: defaultdict(list) for t in frames}
        for k in range(min(demos, *per_file)):
            trajectories = [int(first[f]) + k for f in range(len(per_file))]  # demo k of every file
            grasp_targets = grasps.normalized(np.array(trajectories)) if grasps is not None else None
            for t in frames:
                if any(t >= files.lengths[i] for i in trajectories):
                    continue
                targets = normalizer.normalize(np.stack([actions[i][t] for i in trajectories]))[:, :3]
                row = by_frame[t]
                row["demo_spread"].append(mean_pair_gap(targets))
                for j, i in enumerate(trajectories):
                    step = np.array([t])
                    acts, grasp = first_actions(policy, files.images(i, step)[0], files.proprio(i, step)[0], ids)
                    add_gaps(row, acts, targets, j)
                    if grasp_targets is not None:
                        add_gaps(row, grasp, grasp_targets, j, "grasp_")
    finally:
        files.close()
    rows = {t: row for t, row in by_frame.items() if row["demo_spread"]}
    if not rows:
        raise SpecError(f"--frames {frames}: no demo is that long", "--frames")
    total = {key: [gap for row in rows.values() for gap in row.get(key, [])] for key in GAPS}
    return {**{key: float(np.mean(total[key])) for key in SPREADS}, "frames_per_file": len(total["demo_spread"]),
            "by_frame": {str(t): {key: round(float(np.mean(v)), 4) for key, v in row.items() if not key.endswith("empty_spread")}
                         for t, row in rows.items()},
            "film": film_separation(policy, ids[:-1]), "instructions": texts, "demos": demos, "frames": frames,
            "grasp_scaling": None if grasps is None else {"mean": grasps.mean.round(6).tolist(), "scale": round(grasps.scale, 6)}}


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.evaluate.instruction_sensitivity",
                         "How much the policy's action changes with the instruction, on its own demo frames.",
                         target="RUN_DIR")
    parser.add_argument("--demos", type=int, default=10, help="demos of each file (the first N; default 10)")
    parser.add_argument("--frames", default="0,4,8,12", help="frame indices of each demo (default 0,4,8,12: "
                        "where the tasks' demos part ways)")
    args = parser.parse_intermixed_args(argv)
    run_dir = Path(args.run_dir)
    spec = load_eval_spec(run_dir, args.overrides)
    torch.set_num_threads(1)  # a few hundred single-frame forwards: threads only contend with other jobs
    started = time.time()
    report = sensitivity(spec, run_dir, args.demos, [int(f) for f in args.frames.split(",")])
    report.update(run_dir=str(run_dir), training_hash=training_hash(spec), weights=weights_info(spec, run_dir),
                  seconds=round(time.time() - started, 1))
    label = eval_label(spec)
    if spec.eval.label and spec.eval.weights:  # a set label names no weights: one folder per snapshot
        label += f"-{Path(spec.eval.weights).stem}"
    out = run_dir / "eval" / f"{label}-sensitivity" / "sensitivity.json"
    atomic_write_json(out, report)
    print(f"instruction spread {report['instruction_spread']:.4f}, empty-instruction spread "
          f"{report['empty_spread']:.4f}, demos' spread {report['demo_spread']:.4f} (step {report['weights']['step']}; {out})")
    if report["film"]:
        parts = ", ".join(f"{t} {v['task_part']:.3f} of {v['shared']:.3f}" for t, v in report["film"]["scale"].items())
        print(f"  FiLM: its inputs for two instructions at cosine {report['film']['input_cosine']:.3f}; the "
              f"instruction's own part of its scale against the shared part: {parts}")
    for t, row in report["by_frame"].items():
        print(f"  frame {t}: instruction spread {row['instruction_spread']:.4f}, demos' {row['demo_spread']:.4f}; "
              f"under another task's instruction the action is {row['to_instruction']:.3f} from that task's demo, "
              f"{row['to_frame']:.3f} from the frame's own")
        if "grasp_instruction_spread" in row:
            print(f"    grasp head: spread over instructions {row['grasp_instruction_spread']:.4f}; under another task's "
                  f"instruction {row['grasp_to_instruction']:.3f} from that task's grasp point, "
                  f"{row['grasp_to_frame']:.3f} from the frame's own (centred and scaled, unifs/data/grasp.py)")
    return 0


if __name__ == "__main__":
    run_main(main)
