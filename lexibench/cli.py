"""The ``lexibench`` command line.

Usage and configuration errors print one line and exit 2; nothing prints a traceback
unless ``LEXIBENCH_DEBUG=1`` is set.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys
from pathlib import Path
from typing import Any, Callable

import click
import yaml

from . import __version__
from .errors import LexibenchError
from .limits import DEFAULT_EPISODE_TIMEOUT_S
from .options import FiniteFloatRange

EXPORT_FORMATS = ("markdown", "latex", "csv", "json")


def comma_separated(kind: Callable[[str], Any], what: str, valid: Callable[[Any], bool], requirement: str):
    """A click callback reading ``"a,b,c"`` as a tuple of distinct ``kind`` values, each ``valid``.

    ``what`` names the items for a malformed list ("integers"), ``requirement`` the rule for
    an empty, invalid or repeated one ("distinct non-negative integers"); both errors are
    click's one-line usage errors. For plugins' options too (``--monitor-errors 0,0.1``).
    """
    def callback(ctx, param, value: str | None):
        if value is None:
            return None
        try:
            items = tuple(kind(s) for s in value.split(",") if s.strip())
        except ValueError:
            raise click.BadParameter(f"expected comma-separated {what}, got {value!r}") from None
        if not items or not all(valid(v) for v in items) or len(set(items)) != len(items):
            raise click.BadParameter(f"expected {requirement}, got {value!r}")
        return items

    return callback


_seeds = comma_separated(int, "integers", lambda s: s >= 0, "distinct non-negative integers")


def input_error(error: str | LexibenchError) -> click.ClickException:
    """A click error for bad input that exits with :class:`LexibenchError`'s status (2).

    For plugin commands that turn a ``LexibenchError`` into a click error (so that click's
    own runner, not only :func:`main`, shows it as one line)."""
    wrapped = click.ClickException(str(error))
    wrapped.exit_code = LexibenchError.exit_code if isinstance(error, str) else error.exit_code
    return wrapped


def parse_options(values: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings -> a dict, each value read as YAML (``3`` an int, ``true`` a
    bool, ``[a,b]`` a list, anything else a string); a malformed one is click's one-line
    usage error. For plugins' commands that take ``--option K=V`` style arguments."""
    return _options(None, None, tuple(values))


def _options(ctx, param, values: tuple[str, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for v in values:
        if "=" not in v:
            raise click.BadParameter(f"expected KEY=VALUE, got {v!r}")
        k, raw = v.split("=", 1)
        try:
            out[k.strip()] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise click.BadParameter(f"cannot parse the value of {k!r}: {raw!r}") from None
    return out


def _profile_option(f):
    return click.option("--profile", default=None, metavar="NAME",
                        help="Artifact scale (smoke, quick, paper): build what the arms lack at that scale, "
                             "cached under the artifacts root ($LEXIBENCH_ARTIFACTS, else the checkout's artifacts/), "
                             "and use its seeds x episodes. A LexiconVLA arm: the demos, AtomAction dataset, "
                             "codebooks, adapter and code-conditioned policy; a trainable backbone's arm: its policy "
                             "on the profile's demos; an untrainable one (random, expert): nothing. --lexicon alone "
                             "builds at the quick scale.")(f)


def _prepare_arms(arms, suite, profile: str | None, quiet: bool) -> dict[str, Any]:
    """Let plugins build what the arms need (hook ``prepare_arms``); the profile's plan, if any."""
    from .plugins import get_registry

    say = (lambda line: None) if quiet else (lambda line: click.echo(line, err=True))
    results = [r for r in get_registry().pm.hook.prepare_arms(arms=arms, suite=suite, profile=profile, progress=say)
               if r]
    if profile is not None and not results:
        raise LexibenchError(f"--profile {profile}: no installed plugin prepares arms (the lexicon plugin does)")
    plan: dict[str, Any] = {}
    for r in results:
        plan.update(r)
    return plan


def _workers(ctx, param, value):
    from .executors import parse_workers

    try:
        return parse_workers(value)
    except LexibenchError as exc:
        raise click.BadParameter(str(exc).replace("--workers must be", "expected")) from None


def _tasks(ctx, param, value: str | None):
    if value is None:
        return None
    tasks = tuple(t.strip() for t in value.split(",") if t.strip())
    if not tasks:
        raise click.BadParameter(f"expected comma-separated task names, got {value!r}")
    twice = sorted({t for t in tasks if tasks.count(t) > 1})
    if twice:
        raise click.BadParameter(f"task(s) named twice: {', '.join(twice)}")
    return tasks


def _run_id(ctx, param, value: str | None):
    # a run id names a directory under the results root; a path would leave it (--out takes paths);
    # isprintable() is also False for newlines and for the surrogate escapes of non-UTF-8 bytes
    if value is not None and (not value.strip() or value in (".", "..") or "/" in value or os.sep in value
                              or not value.isprintable()):
        raise click.BadParameter(f"expected a plain, printable name (a directory goes to --out), got {value!r}")
    return value


def _out_dir(ctx, param, value: str | None):
    # isprintable() is also False for the surrogate escapes of bytes that are not UTF-8
    if value is not None and (not value.strip() or not value.isprintable()):
        raise click.BadParameter(f"expected a directory path, got {value!r}")
    return value


def ensure_group(cli: click.Group, name: str, help_text: str) -> click.Group:
    """The subgroup ``name`` of ``cli``, created if no plugin attached it yet.

    Plugins share groups such as ``train`` (``train codebook``, ``train policy``,
    ``train adapter``) and ``dataset``: each calls this and adds its own subcommands, in
    whatever order pluggy runs their ``register_commands``.
    """
    existing = cli.commands.get(name)
    if isinstance(existing, click.Group):
        return existing
    group = click.Group(name=name, help=help_text)
    cli.add_command(group)
    return group


def _attach_ablation_options(cmd: click.Command) -> None:
    """Add the options of the plugins' ablation variants to ``ablate`` (once)."""
    if getattr(cmd, "_variants_attached", False):
        return
    cmd._variants_attached = True
    from .ablation import ablation_variants

    taken = {n for p in cmd.params for n in (p.opts or [])}
    for variant in ablation_variants():
        clash = taken.intersection(variant.option.opts)
        if clash:
            raise LexibenchError(f"plugin {variant.plugin!r}: ablate already has the option {sorted(clash)[0]}")
        cmd.params.append(variant.option)
        taken.update(variant.option.opts)


class LexibenchGroup(click.Group):
    """Adds the commands plugins register, loading plugins only when an unknown command is asked for."""

    _plugin_commands_loaded = False

    def _load_plugin_commands(self) -> None:
        if self._plugin_commands_loaded:
            return
        self._plugin_commands_loaded = True
        from .plugins import get_registry

        get_registry().pm.hook.register_commands(cli=self)

    def get_command(self, ctx, cmd_name):
        cmd = super().get_command(ctx, cmd_name)
        if cmd is None:
            self._load_plugin_commands()
            cmd = super().get_command(ctx, cmd_name)
        if cmd is not None and cmd_name == "ablate":
            _attach_ablation_options(cmd)
        return cmd

    def list_commands(self, ctx):
        self._load_plugin_commands()
        return super().list_commands(ctx)


@click.group(cls=LexibenchGroup)
@click.version_option(__version__, prog_name="lexibench")
def cli() -> None:
    """lexibench: evaluate keyframe manipulation policies on task suites (LexiconVLA protocol)."""


def _run_common(f):
    for opt in reversed([
        click.option("--suite", "suite_name", required=True, help="Suite name (lexibench/suites/NAME.yaml, ./suites/ or $LEXIBENCH_SUITE_PATH) or path."),
        click.option("--seeds", callback=_seeds, help="Comma-separated seeds (default: the suite's, 0,1,2)."),
        click.option("--episodes", type=click.IntRange(min=1), help="Episodes per task and seed (default: the suite's, 25)."),
        click.option("--tasks", "task_names", callback=_tasks, help="Comma-separated subset of the suite's tasks."),
        click.option("--workers", callback=_workers, default="auto", show_default=True, metavar="N|auto",
                     help="Worker processes; auto: the machine's cores, capped by memory at 2 GiB each "
                          "($LEXIBENCH_WORKERS overrides auto)."),
        click.option("--executor", "executor_kind", type=click.Choice(["local", "ray"]), default="local",
                     show_default=True, help="local: serial or a process pool; ray: Ray actors."),
        click.option("--address", help="Ray cluster address (default: a private local cluster on loopback)."),
        click.option("--ray-num-cpus", type=FiniteFloatRange(min=0, min_open=True), default=1.0, show_default=True,
                     help="CPUs per Ray worker."),
        click.option("--ray-num-gpus", type=FiniteFloatRange(min=0), default=0.0, show_default=True,
                     help="GPUs (or a fraction) per Ray worker, for policy inference."),
        click.option("--episode-timeout", type=FiniteFloatRange(min=0), default=DEFAULT_EPISODE_TIMEOUT_S,
                     show_default=True, metavar="SECONDS", help="Wall-clock limit of one episode; past it the episode is recorded "
                                             "as wall_timeout and the run goes on (0: no limit)."),
        click.option("--out", type=click.Path(file_okay=False), callback=_out_dir,
                     help="Run directory (default: $LEXIBENCH_RESULTS/RUN_ID, else results/RUN_ID)."),
        click.option("--run-id", callback=_run_id, help="Run id; an existing run with this id is resumed."),
        click.option("--resume", is_flag=True, help="Complete an existing run of the same command (starts it when --out holds none, so one command both starts and completes a run)."),
        click.option("--sim-option", "sim_options", multiple=True, callback=_options, metavar="KEY=VALUE",
                     help="Simulator option (repeatable), overriding the suite's simulator_options."),
        click.option("--quiet", is_flag=True, help="No progress display and no tables."),
        click.option("--json", "as_json", is_flag=True, help="Print a JSON summary instead of tables."),
    ]):
        f = opt(f)
    return f


def _video_options(f):
    """``--record-video K`` and ``--record-failures`` (rollout videos, see lexibench.video)."""
    f = click.option("--record-failures", is_flag=True,
                     help="Also record every failed episode (all are recorded; successful ones beyond K are dropped).")(f)
    return click.option("--record-video", type=click.IntRange(min=0), default=0, show_default=True, metavar="K",
                        help="Record MP4 videos of the first K episodes of every task into RUN/videos/.")(f)


def _recording(record_video: int, record_failures: bool):
    from .video import RecordingRequest

    request = RecordingRequest(first=record_video, failures=record_failures)
    return request if request.active else None


def _execute(suite_name, seeds, episodes, task_names, workers, executor_kind, address, ray_num_cpus, ray_num_gpus,
             out, run_id, resume, sim_options, quiet, as_json, arms, recording=None, profile=None,
             episode_timeout=None):
    from .evaluate import check_names, check_run_dir, default_run_id, evaluate, results_root
    from .executors import make_executor
    from .plugins import get_registry
    from .protocol import RunConfig
    from .report import build_tables, render_text, to_json
    from .suite import resolve_suite

    suite = resolve_suite(suite_name)
    # what is cheap to check goes before the plugins prepare the arms (that can build for hours)
    if out and run_id:
        raise LexibenchError("give either --out or --run-id, not both")
    check_names(get_registry(), suite.simulator, arms, {**suite.simulator_options, **sim_options})
    if out:
        check_run_dir(out)
    plan = _prepare_arms(arms, suite, profile, quiet or as_json)
    if profile is not None:  # an explicit profile also sets the evaluation scale; else the suite's protocol
        seeds = seeds or (tuple(plan["seeds"]) if plan.get("seeds") else None)
        episodes = episodes or plan.get("episodes")
    config = RunConfig(
        suite=suite, seeds=seeds or suite.seeds, episodes=episodes or suite.episodes, arms=arms,
        simulator=suite.simulator, simulator_options={**suite.simulator_options, **sim_options}, tasks=task_names,
    )
    explicit = bool(out or run_id)
    run_dir = Path(out) if out else results_root() / (run_id or default_run_id(config, results_root()))
    if (run_dir / "manifest.json").exists() and not (resume or explicit):
        raise LexibenchError(f"{run_dir} already holds this run; add --resume to complete it, "
                             "or --run-id/--out for a new one")
    executor = make_executor(workers, executor_kind, address, ray_num_cpus, ray_num_gpus,
                             time_limit_s=episode_timeout or None)
    summary = evaluate(config, run_dir, workers=workers, show_progress=not (quiet or as_json), executor=executor,
                       recording=recording)
    if as_json:
        tables = build_tables([str(run_dir)])
        click.echo(json.dumps({"run_dir": str(run_dir), "planned": summary.planned, "completed": summary.completed,
                               "ran": summary.ran, "status": summary.status, "crashed": summary.crashed,
                               **to_json(tables)}, indent=2, default=str))
    elif not quiet:
        if summary.completed:
            click.echo(render_text(build_tables([str(run_dir)])))
        lost = f"; {summary.crashed} lost to worker crashes" if summary.crashed else ""
        click.echo(f"run directory: {run_dir} ({summary.completed}/{summary.planned} episodes, {summary.status}{lost})")
        if summary.errors:
            click.echo(f"{summary.errors} of the {summary.ran} episode(s) run ended in an exception (reason policy_error "
                       "or simulator_error): each record's `error` and `traceback` say where", err=True)
    if summary.worker_crashes and not summary.crashed:
        click.echo(f"{summary.worker_crashes} worker process(es) died under an episode; each such episode ran again "
                   "on a fresh worker (manifest: worker_crashes)", err=True)
    if summary.crashed:  # even with --quiet: these episodes have no result yet
        click.echo(f"{summary.crashed} episode(s) lost to worker crashes after retries (recorded as worker_crashed, "
                   "left out of the tables); rerun the command with --resume to run them again", err=True)
    if summary.third_party_lines and not as_json:
        from .thirdparty import LOG_NAME

        click.echo(f"{summary.third_party_lines} third-party log line(s) (the simulator's dependencies) went to "
                   f"{Path(run_dir) / LOG_NAME}", err=True)
    return run_dir, summary


@cli.command()
@_run_common
@click.option("--backbone", required=True, help="Backbone plugin name (see `lexibench plugins`).")
@click.option("--backbone-option", "backbone_options", multiple=True, callback=_options, metavar="KEY=VALUE",
              help="Option passed to the backbone factory (repeatable).")
@click.option("--lexicon", is_flag=True, help="Wrap the backbone with LexiconVLA.")
@click.option("--planner", default=None, help="Planner plugin for --lexicon.")
@click.option("--wrapper", default="lexiconvla", show_default=True, help="Wrapper plugin used by --lexicon.")
@click.option("--wrapper-option", "wrapper_options", multiple=True, callback=_options, metavar="KEY=VALUE",
              help="Option of the --lexicon wrapper (repeatable; values read as YAML), e.g. adapter=DIR.")
@click.option("--planner-option", "planner_options", multiple=True, callback=_options, metavar="KEY=VALUE",
              help="Option of the --lexicon planner (repeatable; values read as YAML), e.g. grasp_check=true.")
@_profile_option
@_video_options
def run(suite_name, seeds, episodes, task_names, workers, executor_kind, address, ray_num_cpus, ray_num_gpus,
        episode_timeout, out, run_id, resume, sim_options, quiet, as_json, backbone, backbone_options, lexicon, planner,
        wrapper, wrapper_options, planner_options, profile, record_video, record_failures):
    """Evaluate one backbone on a suite; with --lexicon, the backbone AND LexiconVLA around it on one plan."""
    from .evaluate import run_arms

    arms = run_arms(backbone, backbone_options, lexicon, planner, wrapper, wrapper_options, planner_options)
    _execute(suite_name, seeds, episodes, task_names, workers, executor_kind, address, ray_num_cpus, ray_num_gpus,
             out, run_id, resume, sim_options, quiet, as_json, arms, _recording(record_video, record_failures),
             profile=profile, episode_timeout=episode_timeout)


@cli.command()
@_run_common
@click.option("--ablation", "ablation_name", default="table2", show_default=True,
              help="Ablation file or name in lexibench/suites/ablations/ (table2: the paper's module ablation).")
@click.option("--backbone", default=None, help="Backbone for arms that do not name one.")
@_profile_option
@_video_options
def ablate(suite_name, seeds, episodes, task_names, workers, executor_kind, address, ray_num_cpus, ray_num_gpus,
           episode_timeout, out, run_id, resume, sim_options, quiet, as_json, ablation_name, backbone,
           profile, record_video, record_failures, **variant_values):
    """Evaluate every arm of an ablation on one plan (identical episodes for every arm); writes its plots.

    Plugins add arm families behind options of their own (hook register_ablation_variants;
    the lexicon plugin: --codebook-sizes, --monitor-errors)."""
    from .ablation import ablation_variants, add_variant_arms, asked_variants, load_ablation

    ablation = load_ablation(ablation_name, backbone)
    variants = asked_variants(ablation_variants(), variant_values)
    arms = add_variant_arms(list(ablation.arms), variants, variant_values)
    run_dir, summary = _execute(suite_name, seeds, episodes, task_names, workers, executor_kind, address,
                                ray_num_cpus, ray_num_gpus, out, run_id, resume, sim_options, quiet, as_json, arms,
                                _recording(record_video, record_failures), profile=profile,
                                episode_timeout=episode_timeout)
    plotted = [v for v in variants if v.plot is not None]
    if summary.completed and plotted:
        from .report import build_tables

        tables = build_tables([str(run_dir)])
        for v in plotted:
            path = v.plot(tables, Path(run_dir), list(ablation.arms))
            if path is not None and not (quiet or as_json):
                click.echo(f"plot written to {path}")


for _param in ablate.params:  # `ablate --backbone NAME` alone runs the 26-task protocol
    if _param.name == "suite_name":
        _param.required, _param.default, _param.show_default = False, "rlbench26", True


def _tables(runs, baseline):
    """The runs' tables; a line on stderr for each run holding records outside its plan."""
    from .report import build_tables

    tables = build_tables(runs, baseline)
    for line in tables.results.warnings():
        click.echo(line, err=True)
    return tables


@cli.command()
@click.argument("runs", nargs=-1, type=click.Path())
@click.option("--baseline", help="Compare every method against this one (default: each lexicon arm against its backbone).")
@click.option("--reference", "references", multiple=True, help="Also print a published reference table (lexibench/suites/references/NAME.yaml).")
@click.option("--markdown", is_flag=True, help="Markdown instead of plain text.")
def table(runs, baseline, references, markdown):
    """Print the main table (Unseen/Seen/Overall with gains) and the per-task tables."""
    from .references import render_reference
    from .report import render_text

    if not runs and not references:
        raise LexibenchError("give at least one run directory or --reference NAME")
    fmt = "github" if markdown else "simple"
    rendered = [render_reference(ref, fmt) for ref in references]  # an unknown name fails before any table
    if runs:
        click.echo(render_text(_tables(runs, baseline), fmt))
    for text in rendered:
        click.echo(text)


@cli.command()
@click.argument("runs", nargs=-1, required=True, type=click.Path())
@click.option("--format", "fmt", type=click.Choice(EXPORT_FORMATS), default="markdown", show_default=True)
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="File to write (default: stdout).")
@click.option("--baseline", help="Compare every method against this one.")
def export(runs, fmt, output, baseline):
    """Write the tables as Markdown, LaTeX (booktabs), CSV (per-task) or JSON."""
    from .report import export as do_export, write_output

    write_output(do_export(_tables(runs, baseline), fmt), output)


@cli.command()
@click.argument("runs", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", type=click.Path(dir_okay=False), default="report.html", show_default=True,
              help="HTML file to write (videos are linked relative to it).")
@click.option("--baseline", help="Compare every method against this one.")
def report(runs, output, baseline):
    """Write one static HTML page: tables, ablation, plots, provenance, episodes with videos."""
    from .html_report import write_report

    path = write_report(list(runs), output, baseline, warn=lambda line: click.echo(line, err=True))
    click.echo(f"report written to {path}")


@cli.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def plugins(as_json):
    """List the installed plugins, their versions, hooks and what they registered."""
    from .plugins import get_registry

    registry = get_registry()
    infos = registry.plugins()
    if as_json:
        failed = [{"name": n, "error": e} for n, e in registry.failed.items()]
        click.echo(json.dumps([i.__dict__ for i in infos] + failed, indent=2))
        return
    if not infos:
        click.echo("no plugins loaded")
    for name, error in registry.failed.items():
        click.echo(f"{name} FAILED TO LOAD: {error}")
    for i in infos:
        dist = f" ({i.distribution} {i.distribution_version or ''})".replace(" )", ")") if i.distribution else ""
        click.echo(f"{i.name} {i.version or ''}".rstrip() + dist)
        click.echo(f"  hooks: {', '.join(i.hooks) or '-'}")
        for kind, names in i.registered.items():
            click.echo(f"  {kind}s: {', '.join(names)}")


@cli.group(invoke_without_command=True)
@click.pass_context
def suites(ctx):
    """List the suites (``lexibench suites show NAME`` prints one)."""
    if ctx.invoked_subcommand is not None:
        return
    from tabulate import tabulate

    from .suite import find_suites, load_suite_file

    rows = []
    for name, path in find_suites().items():
        try:
            s = load_suite_file(path)
            splits = {sp: sum(t.split == sp for t in s.tasks) for sp in ("seen", "unseen")}
            rows.append([name, len(s.tasks), splits["seen"], splits["unseen"], ",".join(map(str, s.seeds)),
                         s.episodes, s.description])
        except LexibenchError as exc:
            rows.append([name, "-", "-", "-", "-", "-", f"INVALID: {exc}"])
    click.echo(tabulate(rows, ["suite", "tasks", "seen", "unseen", "seeds", "episodes", "description"]))


@suites.command("show")
@click.argument("name")
@click.option("--render", "render_dir", type=click.Path(file_okay=False),
              help="Write a start and an end image per task (one rollout) and a README.md gallery here.")
@click.option("--backbone", default="expert", show_default=True, help="Backbone of the gallery rollouts.")
@click.option("--image-size", type=click.IntRange(min=32, max=2048), default=256, show_default=True)
def suites_show(name, render_dir, backbone, image_size):
    """Print one suite, resolved (defaults filled in); with --render, a gallery of its tasks."""
    from .suite import resolve_suite

    s = resolve_suite(name)
    if render_dir:
        from .gallery import render_gallery

        rows = render_gallery(s, Path(render_dir), backbone, {"image_size": image_size},
                              progress=lambda r: click.echo(f"{r['task']}: {'success' if r['success'] else 'FAILED'} "
                                                            f"in {r['keyframes']} keyframes", err=True))
        click.echo(f"gallery of {len(rows)} tasks written to {Path(render_dir) / 'README.md'}")
        return
    click.echo(yaml.safe_dump(s.to_dict(), sort_keys=False, allow_unicode=True).rstrip())
    click.echo(f"# file: {s.path}\n# digest: {s.digest()}")


@cli.command()
@click.option("--suite", "suite_name", default="smoke", show_default=True,
              help="Suite whose simulator (and simulator options) to describe.")
@click.option("--sim-option", "sim_options", multiple=True, callback=_options, metavar="KEY=VALUE",
              help="Simulator option (repeatable), overriding the suite's.")
@click.option("--json", "as_json", is_flag=True, help="JSON instead of YAML.")
def spec(suite_name, sim_options, as_json):
    """Print the observation and action spec a policy works with (shapes, dtypes, units, frames)."""
    from .plugins import get_registry
    from .suite import resolve_suite

    s = resolve_suite(suite_name)
    registry = get_registry()
    sim = registry.build("simulator", s.simulator, **{**s.simulator_options, **sim_options})
    try:
        data = sim.spec()
    finally:
        sim.close()
    if data is None:
        raise LexibenchError(f"simulator {s.simulator!r} publishes no spec")
    click.echo(json.dumps(data, indent=2) if as_json else spec_text(data))


def spec_text(data: dict) -> str:
    """The YAML ``lexibench spec`` prints (docs/spec.md holds it for the smoke suite)."""
    return yaml.safe_dump(data, sort_keys=False, width=110, allow_unicode=True, default_flow_style=None).rstrip()


@cli.command()
@click.option("--suite", "suite_name", default="smoke", show_default=True, help="Suite holding the task.")
@click.option("--task", "task_name", required=True, help="Task name (as in the suite).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--episode", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--sim-option", "sim_options", multiple=True, callback=_options, metavar="KEY=VALUE",
              help="Simulator option (repeatable), overriding the suite's.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Write the images (PNG), the arrays (NPZ), the point cloud (PLY + a picture) and a JSON summary here.")
def inspect(suite_name, task_name, seed, episode, sim_options, out):
    """Show one real observation of a task and the context a learned policy gets."""
    from .inspector import inspect_task
    from .plugins import get_registry
    from .suite import resolve_suite

    s = resolve_suite(suite_name)
    if task_name not in [t.name for t in s.tasks]:  # one line before the simulator starts
        raise LexibenchError(f"unknown task {task_name!r} for suite {s.name!r} (have: {', '.join(t.name for t in s.tasks)})")
    sim = get_registry().build("simulator", s.simulator, **{**s.simulator_options, **sim_options})
    try:
        sim.check()
        summary = inspect_task(sim, s, task_name, seed, episode, out)
    finally:
        sim.close()
    click.echo(yaml.safe_dump(summary, sort_keys=False, width=110, allow_unicode=True,
                              default_flow_style=None).rstrip())
    if out:
        click.echo(f"# written to {out}: <camera>_rgb|depth|segmentation.png, observation.npz, point_cloud.ply, "
                   "point_cloud.png, observation.json")


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False))
def validate(file):
    """Check a suite file (and, if its simulator is installed, that it knows every task)."""
    from .plugins import get_registry
    from .suite import load_suite_file

    s = load_suite_file(file)
    registry = get_registry()
    if s.simulator in registry.names("simulator"):
        sim = registry.build("simulator", s.simulator, **s.simulator_options)
        try:
            for i, t in enumerate(s.tasks):
                try:
                    sim.validate_task(t)
                except LexibenchError as exc:
                    raise LexibenchError(f"{file}: tasks[{i}].sim_task: {exc}") from None
        finally:
            sim.close()
        note = f"tasks checked against simulator {s.simulator!r}"
    else:
        known = ", ".join(registry.names("simulator")) or "none"
        raise LexibenchError(f"{file}: unknown simulator {s.simulator!r} (installed: {known})")
    click.echo(f"{file}: valid suite {s.name!r} with {len(s.tasks)} tasks ({note})")


def _run_command(config: dict[str, Any]) -> str:
    """The ``lexibench run`` command line of a one-arm run's manifest configuration."""
    import shlex

    arm = config["arms"][0]
    parts = ["lexibench", "run", "--suite", config["suite"]["name"], "--backbone", arm["backbone"]]
    for k, v in sorted(arm.get("backbone_options", {}).items()):
        parts += ["--backbone-option", f"{k}={v}"]
    parts += ["--seeds", ",".join(str(s) for s in config["seeds"]), "--episodes", str(config["episodes"])]
    if config.get("tasks"):
        parts += ["--tasks", ",".join(config["tasks"])]
    return " ".join(shlex.quote(p) for p in parts)


@cli.group()
def zoo():
    """The model zoo: trained artifacts in the repository's zoo/ folder, with their cards."""


@zoo.command("list")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output (the cards).")
def zoo_list(as_json):
    """One line per entry: kind, backbone, suite, steps, measured success, status."""
    from tabulate import tabulate

    from . import zoo as zoo_mod

    cards = zoo_mod.entries()
    if as_json:
        click.echo(json.dumps(cards, indent=2))
        return
    if not cards:
        click.echo(f"no zoo entries under {zoo_mod.zoo_root()}")
        return
    rows = []
    for c in cards:
        sched = c["training"]["schedule"]
        ev = c.get("evaluation") or {}
        measured = zoo_mod.format_groups((g, v) for g, v in ev.get("groups", {}).items() if g != "overall")
        planned = sched.get("steps_planned")
        picked = zoo_mod.find(c["kind"], backbone=c.get("backbone"), suite=c.get("suite"),
                              subtask_codes=bool(c.get("subtask_codes")))
        rows.append([c["name"], c["kind"], c.get("backbone") or "-", c.get("suite") or "-",
                     f"{sched['steps_done']:,}" + (f"/{planned:,}" if planned else ""), measured or "-", c["status"],
                     "yes" if picked is not None and picked[1]["name"] == c["name"] else ""])
    click.echo(tabulate(rows, ["entry", "kind", "backbone", "suite", "steps", "measured", "status", "default"]))
    click.echo("default: the entry a run loads for its (kind, backbone, suite) when neither --backbone-option "
               "checkpoint=... nor a checkpoint you trained says otherwise; of several, the best measured on its suite")


@zoo.command("show")
@click.argument("name")
def zoo_show(name):
    """Print one entry's card."""
    from . import zoo as zoo_mod

    card = zoo_mod.load_card(name)
    click.echo(yaml.safe_dump(card, sort_keys=False, width=110, allow_unicode=True).rstrip())


@zoo.command("validate")
def zoo_validate():
    """Validate every card against the schema and every weights file as safetensors (no pickles);
    exit 2 on the first invalid one."""
    from . import zoo as zoo_mod

    cards = zoo_mod.entries()
    files = sum(zoo_mod.check_weights(zoo_mod.entry_dir(c["name"])) for c in cards)
    click.echo(f"{len(cards)} zoo card(s) and {files} safetensors file(s) valid under {zoo_mod.zoo_root()}")


@zoo.command("record")
@click.argument("name")
@click.argument("runs", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False))
@click.option("--step", type=click.IntRange(min=0), default=None,
              help="Training step the runs evaluated [default: the entry's steps done].")
@click.option("--note", default=None, help="A remark for the history line.")
def zoo_record(name, runs, step, note):
    """Write the measured evaluation of finished RUNS (one arm) into entry NAME's card."""
    from . import zoo as zoo_mod
    from .store import load_manifest

    card = zoo_mod.load_card(name)
    if step is None:
        step = int(card["training"]["schedule"]["steps_done"])
    commands = []
    for r in runs:
        m = load_manifest(r)
        if m.get("completed", 0) < m.get("planned", 0):
            raise LexibenchError(f"run {r} is incomplete ({m.get('completed')}/{m.get('planned')} episodes): "
                                 "finish it with --resume first")
        _check_runs_evaluated(r, m, card)
        commands.append(_run_command(m["config"]))
    command = " && ".join(commands)
    ev = zoo_mod.evaluation_from_runs(runs, command, step)
    card = zoo_mod.record_evaluation(name, ev, note)
    click.echo(zoo_mod.summary(card))


def _check_runs_evaluated(run: str, manifest: dict, card: dict) -> None:
    """A run recorded into a card must have evaluated that entry: its one arm runs the card's
    backbone from ``checkpoint=zoo:NAME`` (or the entry's folder)."""
    from . import zoo as zoo_mod

    arms = manifest.get("config", {}).get("arms") or []
    if len(arms) != 1:
        raise LexibenchError(f"run {run} holds {len(arms)} arms; zoo record takes runs of one arm")
    arm = arms[0]
    if card.get("backbone") and arm.get("backbone") != card["backbone"]:
        raise LexibenchError(f"run {run} evaluated backbone {arm.get('backbone')!r}, not entry {card['name']!r}'s "
                             f"{card['backbone']!r}")
    ckpt = str((arm.get("backbone_options") or {}).get("checkpoint", ""))
    entry = zoo_mod.entry_dir(card["name"])
    if ckpt != f"zoo:{card['name']}" and (not ckpt or Path(ckpt).resolve() != entry.resolve()):
        raise LexibenchError(f"run {run} did not evaluate entry {card['name']!r} (its checkpoint option is "
                             f"{ckpt or 'not set'}; run with --backbone-option checkpoint=zoo:{card['name']})")


def main(argv: list[str] | None = None) -> None:
    """Entry point: one clear line and a non-zero exit for every expected failure."""
    # SIGTERM ends a run like Ctrl-C: the manifest is closed as interrupted, records kept.
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    debug = os.environ.get("LEXIBENCH_DEBUG") == "1"
    try:
        cli.main(args=argv, prog_name="lexibench", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.UsageError as exc:  # one line, as every other error (the usage is in --help)
        hint = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx is not None else ""
        click.echo(f"Error: {exc.format_message()}{hint}", err=True)
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except LexibenchError as exc:
        if debug:
            raise
        click.echo(f"Error: {' '.join(str(exc).split())}", err=True)  # one line, whatever a library put in it
        sys.exit(exc.exit_code)
    except pickle.UnpicklingError as exc:  # a weights file that is not tensors only: refused, nothing ran
        if debug:
            raise
        click.echo("Error: a weights file holds more than tensors (a pickle with code or objects); it was not loaded "
                   f"and nothing in it ran ({type(exc).__name__}); use weights from a source you trust", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("interrupted: finished episodes are kept; rerun with --resume to complete the run", err=True)
        sys.exit(130)
    except OSError as exc:  # a path that cannot be read or written (under a file, unwritable, /proc, too long)
        if debug:
            raise
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        click.echo(f"Error: {exc.strerror or exc}{where}", err=True)
        sys.exit(2)
    except Exception as exc:  # a bug: still one line, with a way to get the traceback
        if debug:
            raise
        click.echo(f"internal error: {type(exc).__name__}: {exc} (set LEXIBENCH_DEBUG=1 for the traceback)", err=True)
        sys.exit(1)


if __name__ == "__main__":
    main()
