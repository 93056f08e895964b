"""The lexibench plugin for the LexiconVLA lexicon (entry point ``lexicon`` in group ``lexibench``).

Commands are attached lazily: loading the plugin imports no torch model code.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl
from lexibench_plugins.backbones.conditioning import register_code_conditioning


def _codes():
    from . import codes

    return codes


register_code_conditioning(_codes)  # train policy --subtask-codes takes its codes from here


@hookimpl
def register_commands(cli):
    """Attach the lexicon's click commands (train, analyze, ...) to the ``lexibench`` group."""
    # --- each lexicon module attaches its commands here (one line each, lazy imports) ---
    from .commands_vqaa import attach as attach_vqaa  # VQAA: `train codebook`, `analyze codebook`

    attach_vqaa(cli)
    __import__("lexibench_plugins.lexicon.dataset.commands", fromlist=["attach"]).attach(cli)  # AtomAction dataset
    __import__("lexibench_plugins.lexicon.dataset.commands_segment", fromlist=["attach"]).attach(cli)  # dataset segment-eval
    __import__("lexibench_plugins.lexicon.commands_adapter", fromlist=["attach"]).attach(cli)  # train adapter
    __import__("lexibench_plugins.lexicon.code_measures", fromlist=["attach"]).attach(cli)  # analyze codes
    __import__("lexibench_plugins.lexicon.segmentation", fromlist=["attach"]).attach(cli)  # analyze segments
    from .probe import probe_cmd, probe_table_cmd  # the diagnostic probe: `probe`, `probe-table`

    cli.add_command(probe_cmd)
    cli.add_command(probe_table_cmd)


@hookimpl
def register_ablation_variants(register):
    """``lexibench ablate --codebook-sizes`` and ``--monitor-errors RATES`` (ablation_variants.py)."""
    from .ablation_variants import register as register_lexicon_variants

    register_lexicon_variants(register)


@hookimpl
def register_wrappers(register):
    """Register the LexiconVLA wrapper (``lexiconvla``, the CLI's default; ``lexicon`` is the same)."""
    register("lexiconvla", _lexiconvla, "LexiconVLA: planner + scene-aware adapter codes + backbone (Algorithm 1)")
    register("lexicon", _lexiconvla, "alias of lexiconvla")


@hookimpl
def prepare_arms(arms, suite, profile, progress):
    """Build the demos, dataset, codebooks, adapters and policies the arms need (cached; see pipeline.py)."""
    from .pipeline import prepare_arms as prepare

    return prepare(arms, suite, profile, progress)


def _lexiconvla(**options):
    from .wrapper import LexiconVLAWrapper

    return LexiconVLAWrapper(**options)


@hookimpl
def report_versions():
    """The versions of this plugin's dependencies, for the run manifest."""
    from lexibench.store import package_version

    return {"torch": package_version("torch"), "transformers": package_version("transformers"), "peft": package_version("peft")}
