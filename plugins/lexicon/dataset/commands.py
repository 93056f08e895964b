"""Click commands of the AtomAction dataset: ``lexibench dataset build | stats | show | granularity``.

Only click is imported here; the dataset modules (h5py, pandas, torch) load when a command runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

DEFAULT_DIR = "datasets/atomaction"


def _dir_argument(f):
    return click.argument("dataset_dir", required=False, default=DEFAULT_DIR, type=click.Path(file_okay=False))(f)


@click.command("build")
@click.option("--suite", "suite_name", default="atomaction", show_default=True, help="Suite name or YAML path.")
@click.option("--demos", "demos_dir", type=click.Path(file_okay=False), default=None,
              help="Use the demos in DIR (<task>.h5 files) [default: collect the missing ones into OUT/demos].")
@click.option("--per-task", type=click.IntRange(min=1), default=None,
              help="Demos per task to use (and to collect) [default: all there are; required when collecting].")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes (collection and per-task processing).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Dataset directory [default: datasets/<suite>].")
@click.option("--overrides", "overrides_path", type=click.Path(dir_okay=False), default=None,
              help="Boundary-override YAML (e.g. a filled-in OUT/mismatches.yaml).")
@click.option("--describer", type=click.Choice(["auto", "templates", "endpoint"]), default="auto", show_default=True,
              help="Phase descriptions: template grammar, an OpenAI-compatible endpoint, "
                   "or the endpoint when configured.")
@click.option("--task", "tasks", multiple=True, help="Build only these tasks (repeatable).")
def build_cmd(suite_name, demos_dir, per_task, workers, out_dir, overrides_path, describer, tasks):
    """Segment, label, describe and store expert demos as the AtomAction dataset (resumable)."""
    from lexibench.suite import resolve_suite

    from .build import build_dataset
    from .stats import counts, render_tables

    out = Path(out_dir) if out_dir else Path("datasets") / resolve_suite(suite_name).name
    manifest = build_dataset(out, suite=suite_name, demos_dir=demos_dir, per_task=per_task, workers=workers,
                             overrides_path=overrides_path, describer=describer, tasks=tasks or None,
                             log=lambda s: click.echo(s, err=True))
    click.echo(render_tables(counts(out)))
    click.echo(f"dataset written to {out} ({manifest['counts']['samples']} segments)")


@click.command("stats")
@_dir_argument
@click.option("--json", "as_json", is_flag=True, help="Print the counts as JSON instead of tables.")
@click.option("--no-plot", is_flag=True, help="Skip DIR/stats.png.")
def stats_cmd(dataset_dir, as_json, no_plot):
    """Segments per action and per task (tables) and DIR/stats.png (like the paper's Figure 2)."""
    from .stats import counts, plot, render_tables

    c = counts(dataset_dir)
    if as_json:
        click.echo(json.dumps({k: v for k, v in c.items() if k not in ("pairs", "manifest")}, indent=2))
    else:
        click.echo(render_tables(c))
    if not no_plot:
        p = plot(c, Path(dataset_dir) / "stats.png")
        click.echo(f"picture: {p}", err=as_json)


@click.command("show")
@click.argument("sample_id")
@click.option("--dir", "dataset_dir", type=click.Path(file_okay=False), default=DEFAULT_DIR, show_default=True,
              help="Dataset directory.")
@click.option("--out", "img_dir", type=click.Path(file_okay=False), default=None,
              help="Where to write the start/end images [default: DIR/show/<id with / as _>].")
def show_cmd(sample_id, dataset_dir, img_dir):
    """Print one sample (metadata, descriptions, trajectory summary) and write its start/end images."""
    from .stats import show_sample

    text, written = show_sample(dataset_dir, sample_id, img_dir)
    click.echo(text)
    click.echo(f"images ({len(written)}): {Path(written[0]).parent if written else '-'}")


@click.command("granularity")
@_dir_argument
@click.option("--families", default="pick,place,open,close,turn", show_default=True,
              help="Coarse families to compare (comma-separated; the paper's figure uses pick,place,open,close).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None, help="Also write the result here.")
def granularity_cmd(dataset_dir, families, json_path):
    """Fine AtomAction labels vs coarse five-family labels on 32-step relative end-effector descriptors."""
    from .granularity import compare, render

    result = compare(dataset_dir, [f.strip() for f in families.split(",") if f.strip()])
    click.echo(render(result))
    if json_path:
        from lexibench import atomic

        atomic.write_text(json_path, json.dumps(result, indent=2))


def attach(cli: click.Group) -> None:
    """Add ``build``, ``stats``, ``show`` and ``granularity`` to the shared ``dataset`` group."""
    from lexibench.cli import ensure_group

    group = ensure_group(cli, "dataset", "The AtomAction dataset: build, inspect, evaluate.")
    for cmd in (build_cmd, stats_cmd, show_cmd, granularity_cmd):
        if cmd.name not in group.commands:
            group.add_command(cmd)
