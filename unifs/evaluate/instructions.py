"""python -m unifs.evaluate.instructions RUN_DIR [overrides...]  (or SPEC.yaml: an untrained policy)

Does the policy follow the instruction? On a suite whose tasks start from one scene distribution
(lift_colors), every task's instruction runs on the same scenes (episode i: seed eval.seed + i,
for i < eval.episodes), and so does the empty instruction (the no-instruction control, episode i
assigned task i % n_tasks as in evaluation). An episode runs until the scene shows any of the
suite's tasks done (a cube lifted) or the step budget ends, and records which task it achieved,
or none. The result is a confusion matrix, instruction x task achieved:

    RUN_DIR/eval/<label>-instructions/instructions.json   counts, row rates, following rate (± SE),
                                                          the control's success against its assigned
                                                          tasks beside the chance level, every episode
    RUN_DIR/eval/<label>-instructions/confusion.csv       the counts
    RUN_DIR/eval/<label>-instructions/confusion.md        the table, also printed

e.g. python -m unifs.evaluate.instructions runs/lift_colors-<hash> eval.episodes=100 eval.workers=2
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Sequence

from unifs.atomic import atomic_write_json, atomic_write_text
from unifs.cli import run_main, spec_parser
from unifs.config import Spec, training_hash
from unifs.envs import EpisodeSlot, Protocol, protocol_of
from unifs.errors import SpecError
from unifs.evaluate.closed_loop import ClosedLoopEpisode
from unifs.evaluate.eval_spec import eval_target
from unifs.evaluate.provenance import provenance
from unifs.evaluate.runner import eval_label, run_all
from unifs.evaluate.weights import weights_info

CONTROL = "(no instruction)"
NONE = "none"


def shared_scene_protocol(spec: Spec) -> Protocol:
    protocol = protocol_of(spec.task)
    if not protocol.shared_scenes:
        raise SpecError(f"task.name={spec.task.name}: the instruction check needs a suite whose tasks start from one "
                        "scene distribution, so that only the instruction tells them apart (lift_colors)", "task.name")
    return protocol


def rows_of(protocol: Protocol, episodes: int, seed: int) -> list[tuple[str, list[EpisodeSlot]]]:
    """(label, episodes) of every row: each task's own instruction on the scenes of seeds eval.seed + i,
    then the empty instruction on the same scenes, episode i assigned task i % n. Episode i of row r
    is numbered r * episodes + i (one evaluation runs them all)."""
    rows = [(t.name, [EpisodeSlot(k * episodes + i, seed + i, k, instruction=t.instruction) for i in range(episodes)])
            for k, t in enumerate(protocol.tasks)]
    n = len(rows) * episodes
    control = [EpisodeSlot(n + i, seed + i, s.task, instruction="") for i, s in enumerate(protocol.episodes(episodes, seed))]
    return rows + [(CONTROL, control)]


def confusion(tasks: list[str], rows: list[tuple[str, list[ClosedLoopEpisode]]]) -> dict:
    """Counts and row rates of instruction (rows) x task achieved (tasks, then none); the following rate
    over the task rows (the diagonal); the control row's success against its assigned tasks."""
    columns = [*tasks, NONE]
    counts = [[sum(1 for ep in eps if (NONE if ep.achieved is None else tasks[ep.achieved]) == c) for c in columns]
              for _, eps in rows]
    rates = [[c / max(1, sum(row)) for c in row] for row in counts]
    instructed = [(k, eps) for k, (label, eps) in enumerate(rows) if label != CONTROL]
    n = sum(len(eps) for _, eps in instructed)
    hits = sum(counts[k][k] for k, _ in instructed)
    p = hits / n if n else 0.0
    out = {"instructions": [label for label, _ in rows], "achieved": columns, "counts": counts, "rates": rates,
           "following_rate": p, "following_rate_se": math.sqrt(p * (1 - p) / n) if n else 0.0,
           "per_instruction": {label: rates[k][k] for k, (label, _) in enumerate(rows) if label != CONTROL}}
    control = [eps for label, eps in rows if label == CONTROL]
    if control:
        eps = control[0]
        wins = sum(ep.achieved == ep.suite_task for ep in eps)
        q = wins / len(eps) if eps else 0.0
        out["control"] = {"success_rate": q, "se": math.sqrt(q * (1 - q) / len(eps)) if eps else 0.0,
                          "episodes": len(eps), "achieved_any": sum(ep.achieved is not None for ep in eps) / max(1, len(eps)),
                          "chance_level": 1 / len(tasks)}
    return out


def markdown(result: dict) -> str:
    cols = result["achieved"]
    lines = ["| instruction \\ achieved | " + " | ".join(cols) + " | episodes |", "|:--|" + "--:|" * (len(cols) + 1)]
    for label, counts, rates in zip(result["instructions"], result["counts"], result["rates"]):
        cells = [f"{c} ({100 * r:.0f}%)" for c, r in zip(counts, rates)]
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {sum(counts)} |")
    lines += ["", f"Instruction following: {100 * result['following_rate']:.1f} ± {100 * result['following_rate_se']:.1f} % "
              "of the instructed episodes achieved the task named."]
    if "control" in result:
        c = result["control"]
        lines.append(f"No-instruction control: {100 * c['success_rate']:.1f} ± {100 * c['se']:.1f} % achieved the task "
                     f"assigned to the episode (chance level {100 * c['chance_level']:.1f} %); "
                     f"{100 * c['achieved_any']:.1f} % achieved some task.")
    return "\n".join(lines) + "\n"


def csv_text(result: dict) -> str:
    lines = [",".join(["instruction", *result["achieved"]])]
    lines += [",".join([label, *map(str, counts)]) for label, counts in zip(result["instructions"], result["counts"])]
    return "\n".join(lines) + "\n"


def check_instructions(spec: Spec, run_dir: Path) -> Path:
    """Run every row and write RUN_DIR/eval/<label>-instructions/."""
    protocol = shared_scene_protocol(spec)
    out = run_dir / "eval" / f"{eval_label(spec)}-instructions"
    out.mkdir(parents=True, exist_ok=True)
    weights = weights_info(spec, run_dir)
    start = time.perf_counter()
    planned = rows_of(protocol, spec.eval.episodes, spec.eval.seed)
    done = {ep.index: ep for ep in run_all(spec, run_dir, [s for _, slots in planned for s in slots], until_achieved=True)}
    rows = [(label, [done[s.index] for s in slots]) for label, slots in planned]
    seconds = time.perf_counter() - start
    tasks = [t.name for t in protocol.tasks]
    result = confusion(tasks, rows)
    texts = {t.name: t.instruction for t in protocol.tasks} | {CONTROL: ""}
    report = {
        "label": out.name, "run_dir": str(run_dir), "training_hash": training_hash(spec), "task": spec.task.name,
        "episodes_per_instruction": spec.eval.episodes, "seed": spec.eval.seed,
        "max_steps": protocol.max_steps(spec.eval.max_steps), "exec_horizon": spec.eval.exec_horizon,
        "instruction_texts": texts, "weights": weights, "untrained": spec.eval.untrained,
        "eval_seconds": round(seconds, 1), "workers": spec.eval.workers, **result,
        "per_episode": [{"instruction": label, "episode": ep.index % spec.eval.episodes, "seed": ep.seed, "task": ep.task,
                         "achieved": None if ep.achieved is None else tasks[ep.achieved], "length": ep.length}
                        for label, eps in rows for ep in eps],
        **provenance(spec, protocol, spec.inference_intervals()), "protocol": protocol.summary(),
    }
    atomic_write_json(out / "instructions.json", report)
    atomic_write_text(out / "confusion.csv", csv_text(result))
    atomic_write_text(out / "confusion.md", markdown(result))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.evaluate.instructions", "Instruction following on a shared-scene suite: "
                         "a confusion matrix of instruction x task achieved, with a no-instruction control.",
                         target="RUN_DIR")
    args = parser.parse_intermixed_args(argv)
    spec, run_dir = eval_target(args.run_dir, args.overrides)
    out = check_instructions(spec, run_dir)
    print(markdown_of(out), end="")
    print(f"wrote {out / 'instructions.json'}, {out / 'confusion.csv'}, {out / 'confusion.md'}")
    return 0


def markdown_of(out: Path) -> str:
    return (out / "confusion.md").read_text()


if __name__ == "__main__":
    run_main(main)
