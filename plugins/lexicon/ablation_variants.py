"""The LexiconVLA arm families of ``lexibench ablate`` (hook ``register_ablation_variants``).

- ``--codebook-sizes``: the full arm with the VQAA codebook-size variants x0.25, x0.5 and x2
  of the paper's K_g = 36, K_d = 192 (x1 is the full arm itself); the variant travels in
  ``wrapper_options["codebook_variant"]``, which this plugin's ``prepare_arms`` consumes
  (pipeline.py builds that variant's codebooks, adapter and code policy). Plot:
  ``codebook_sizes.png``.
- ``--monitor-errors RATES``: the full arm with the ``privileged`` planner, whose monitor
  errs at each given rate (the monitor-quality study). Plot: ``monitor_quality.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from lexibench.cli import comma_separated
from lexibench.errors import LexibenchError
from lexibench.protocol import ArmConfig

from .pipeline import CODEBOOK_VARIANT_OPTION

#: ``--codebook-sizes`` arms: (label, VQAA size variant) besides x1 (the full arm).
CODEBOOK_SIZE_ARMS = (("x0.25", "size-x0.25"), ("x0.5", "size-x0.5"), ("x2", "size-x2"))


def full_arm(arms: list[ArmConfig], option: str | None = None) -> ArmConfig | None:
    """The ablation's full LexiconVLA arm: its first wrapped arm without wrapper options or a
    planner of its own, else its first wrapped arm; with ``option``, None is an error."""
    wrapped = [a for a in arms if a.wrapper]
    full = next((a for a in wrapped if not a.wrapper_options and not a.planner), wrapped[0] if wrapped else None)
    if full is None and option:
        raise LexibenchError(f"{option} varies the ablation's LexiconVLA arm, and this ablation has none")
    return full


def codebook_size_arms(arms: list[ArmConfig], value: bool) -> list[ArmConfig]:
    """The codebook-size arms of the ablation's full LexiconVLA arm."""
    if not value:
        return []
    base = full_arm(arms, "--codebook-sizes")
    return [ArmConfig(name=f"codebook {label}", backbone=base.backbone,
                      wrapper=base.wrapper or "lexiconvla", wrapper_options={CODEBOOK_VARIANT_OPTION: variant})
            for label, variant in CODEBOOK_SIZE_ARMS]


def monitor_error_arms(arms: list[ArmConfig], rates: Any) -> list[ArmConfig]:
    """The full LexiconVLA arm with the privileged monitor at each error rate in ``rates``."""
    base = full_arm(arms, "--monitor-errors")
    out = []
    for e in rates or ():
        if not 0.0 <= float(e) <= 1.0:
            raise LexibenchError(f"--monitor-errors: every rate must be in [0, 1], got {e}")
        out.append(ArmConfig(name=f"monitor error {float(e):g}", backbone=base.backbone,
                             wrapper=base.wrapper or "lexiconvla", planner="privileged",
                             planner_options={"error_rate": float(e)}))
    return out


def codebook_size_plot(tables: Any, run_dir: Path, arms: list[ArmConfig]) -> Path | None:
    """Success against codebook size (log scale), the full arm at x1."""
    from lexibench.report import success_curve

    points = [(float(label[1:]), f"codebook {label}") for label, _ in CODEBOOK_SIZE_ARMS]
    full = full_arm(arms)
    if full is not None:
        points.append((1.0, full.name))
    return success_curve(tables, points, run_dir / "codebook_sizes.png", "codebook size (x paper's K_g=36, K_d=192)",
                         "Codebook size", log_x=True)


def monitor_quality_plot(tables: Any, run_dir: Path, arms: list[ArmConfig]) -> Path | None:
    """Success against the privileged monitor's error rate."""
    from lexibench.report import success_curve

    points = []
    for method in set(tables.groups["method"]):
        if method.startswith("monitor error "):
            try:
                points.append((float(method.rsplit(" ", 1)[1]), method))
            except ValueError:
                continue
    return success_curve(tables, points, run_dir / "monitor_quality.png", "privileged monitor error rate",
                         "Monitor quality")


_rates = comma_separated(float, "numbers", lambda r: 0.0 <= r <= 1.0, "distinct rates in [0, 1]")


def register(register_variant) -> None:
    """Register both families (called by the plugin's hook)."""
    register_variant(click.Option(["--codebook-sizes"], is_flag=True,
                                  help="Also the codebook-size arms (x0.25, x0.5, x2; x1 is the full arm)."),
                     codebook_size_arms, codebook_size_plot)
    register_variant(click.Option(["--monitor-errors"], callback=_rates, metavar="RATES",
                                  help="Also the privileged monitor at these error rates, e.g. 0,0.1,0.2,0.3."),
                     monitor_error_arms, monitor_quality_plot)
