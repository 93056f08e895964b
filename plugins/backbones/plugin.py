"""The lexibench plugin for the policy backbones (entry point ``backbones`` in group ``lexibench``).

Factories import their modules when called, so loading the plugin imports no torch model code.
"""

from __future__ import annotations

from lexibench.errors import LexibenchError
from lexibench.hookspecs import hookimpl
from lexibench.options import lazy_factory


@hookimpl
def register_backbones(register):
    """Register the trainable keyframe backbones."""
    # --- each backbone registers here (one line each, lazy factories) ---
    # Every trainable model (the built-ins of registry.BACKBONE_MODULES and the models other
    # packages add with register_keyframe_models) is registered; its factory loads the
    # checkpoint (default: the newest one `train policy` wrote for the suite).
    from .registry import descriptions, third_party

    owners = {name: entry[2] for name, entry in third_party().items()}
    for name, description in sorted(descriptions().items()):
        factory = _factory(name)
        if name in owners:  # `lexibench plugins` lists it under the package that registered the model
            factory.provided_by = owners[name]
        register(name, factory, description)


def _factory(name):
    """A lazy factory: the policy module (and torch) load only when the backbone is built; its
    signature (what the run's option check reads) is the policy factory's."""

    def load():
        from .policy import make_factory

        return make_factory(name)

    return lazy_factory(load)


@hookimpl
def register_commands(cli):
    """Attach the backbones' click commands (``train policy``) to the ``lexibench`` group."""
    # --- the training command is attached here ---
    from .commands import attach

    attach(cli)
    from .bridgevla.pretrain import attach as attach_heatmap_pretraining  # BridgeVLA: `train heatmaps`

    attach_heatmap_pretraining(cli)


@hookimpl
def prepare_arms(arms, suite, profile, progress):
    """Point the run's trainable arms that have no ``checkpoint`` option and no checkpoint of
    the user's own for their training suite (``suite`` option: the run's own suite when the
    user trained one on it, else ``seen``) at their model-zoo entry (``checkpoint=zoo:NAME``, so the
    manifest names it), announcing each in one line with the card's measured numbers."""
    from .registry import descriptions

    trainable = set(descriptions())
    for arm in arms:
        if arm.backbone not in trainable:
            continue
        opts = arm.backbone_options
        if opts.get("checkpoint") and not str(opts["checkpoint"]).startswith("zoo:"):
            continue
        from lexibench import zoo

        from .policy import resolve_checkpoint, trained_checkpoint

        run_suite = getattr(suite, "name", str(suite))
        if "suite" not in opts and run_suite not in ("seen", "unseen") and not opts.get("checkpoint") and \
                trained_checkpoint(arm.backbone, run_suite, bool(opts.get("subtask_codes", False))) is not None:
            # a policy trained with `train policy --suite RUN_SUITE` (e.g. smoke) serves that suite's runs
            opts["suite"] = run_suite
            progress(f"{arm.name}: using the checkpoint trained with --suite {run_suite}")
        try:
            path, source = resolve_checkpoint(arm.backbone, opts.get("checkpoint"), str(opts.get("suite", "seen")),
                                              bool(opts.get("subtask_codes", False)))
        except LexibenchError:  # the factory reports it in its own words
            continue
        if source == "zoo":
            opts["checkpoint"] = f"zoo:{path.name}"
            progress(f"{arm.name}: using {zoo.summary(zoo.load_card(path))}")
    return None


@hookimpl
def report_versions():
    """The versions of this plugin's dependencies, for the run manifest."""
    from lexibench.store import package_version

    return {"torch": package_version("torch"), "safetensors": package_version("safetensors")}
