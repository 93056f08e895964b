"""``lexibench dataset segment-eval``: measure the rule-based segmenter against the expert's
ground-truth phase boundaries (docs/dataset-segmentation.md).

Only click is imported here; numpy and h5py load when the command runs.
"""

from __future__ import annotations

import click

from lexibench import atomic
from lexibench.errors import LexibenchError


@click.command("segment-eval")
@click.option("--demos", "demos_path", required=True, type=click.Path(),
              help="A demo file (<task>.h5 from `demos collect`) or a directory of them.")
@click.option("--tol", type=click.IntRange(min=0), default=3, show_default=True,
              help="Boundary match tolerance in frames.")
@click.option("--overrides", "overrides_path", type=click.Path(dir_okay=False), default=None,
              help="Boundary-override YAML (plugins/lexicon/dataset/overrides.py); its demos use its boundaries.")
@click.option("--task", "tasks", multiple=True, help="Evaluate only these tasks (repeatable).")
@click.option("--max-retries", type=click.IntRange(min=0), default=6, show_default=True,
              help="Re-segmentations the phase-count prior may make per demo.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Also write the per-task, overall and per-demo results here.")
@click.option("--mismatches", "mismatches_path", type=click.Path(dir_okay=False), default=None,
              help="Write the demos that still mismatch here, as an override file to edit.")
def segment_eval(demos_path: str, tol: int, overrides_path: str | None, tasks: tuple[str, ...], max_retries: int,
                 json_path: str | None, mismatches_path: str | None) -> None:
    """Phase-count agreement and boundary precision/recall/F1 of the segmenter, per task."""
    from .overrides import load_overrides, write_mismatch_list
    from .segment import evaluate, format_evaluation, read_demo_states

    overrides = load_overrides(overrides_path) if overrides_path else None
    demos = read_demo_states(demos_path)
    if tasks:
        known = {d.task for d in demos}
        unknown = sorted(set(tasks) - known)
        if unknown:
            raise LexibenchError(f"no demos of task(s) {', '.join(unknown)} in {demos_path}")
        demos = [d for d in demos if d.task in set(tasks)]
    if not demos:
        raise LexibenchError(f"{demos_path}: holds no demos")
    result = evaluate(demos, tol=tol, max_retries=max_retries, overrides=overrides)
    click.echo(format_evaluation(result))
    if json_path:
        atomic.write_json(json_path, {**result, "command": {"demos": str(demos_path), "tol": tol,
                                                            "overrides": overrides_path, "tasks": list(tasks)}},
                          indent=1)
    if mismatches_path:
        write_mismatch_list(mismatches_path, result["mismatches"])
        click.echo(f"{len(result['mismatches'])} mismatching demo(s) listed in {mismatches_path}")


def attach(cli: click.Group) -> None:
    """Add ``segment-eval`` to the shared ``dataset`` group."""
    from lexibench.cli import ensure_group

    ensure_group(cli, "dataset", "The AtomAction dataset (build, stats, segmentation...).").add_command(segment_eval)
