"""The pluggy hook specifications of lexibench.

Every hook receives a ``register`` callback, so one plugin can register many objects
and the core validates what it receives. ``register(name, factory, description="")``
takes a unique name and a factory: a callable that builds the object from keyword
options, once per worker process.
"""

import pluggy

hookspec = pluggy.HookspecMarker("lexibench")
hookimpl = pluggy.HookimplMarker("lexibench")


@hookspec
def register_simulators(register):
    """Register simulator backends. Factories return a :class:`lexibench.interfaces.Simulator`."""


@hookspec
def register_backbones(register):
    """Register keyframe policies (backbones). Factories return a :class:`lexibench.interfaces.Policy`."""


@hookspec
def register_keyframe_models(register):
    """Register trainable keyframe models for ``lexibench train policy`` (backbones plugin).

    ``register(name, model, description="")``: ``model`` is a
    ``lexibench_plugins.backbones.base.KeyframeBackbone`` subclass, or the import path
    ``"package.module:ClassName"`` of one (loaded only when the model is trained or run).
    The backbones plugin then registers a backbone ``name`` that loads its checkpoints, so
    ``lexibench run --backbone name`` works like it does for rvt. See CONTRIBUTING.md.
    """


@hookspec
def register_planners(register):
    """Register planners (PLAN and MONITOR). Factories return a :class:`lexibench.interfaces.Planner`."""


@hookspec
def register_wrappers(register):
    """Register policy wrappers such as LexiconVLA. Factories return a :class:`lexibench.interfaces.Wrapper`."""


@hookspec
def register_commands(cli):
    """Add click commands to the ``lexibench`` group (e.g. ``demos``, ``train``)."""


@hookspec
def prepare_arms(arms, suite, profile, progress):
    """Build what the arms of a run need and fill their options in, before the run starts.

    Called by ``lexibench run`` and ``lexibench ablate`` with the run's arms
    (:class:`lexibench.protocol.ArmConfig`, to be edited in place, e.g. a
    ``backbone_options["checkpoint"]`` or a ``wrapper_options["adapter"]`` path), the resolved
    :class:`lexibench.suite.Suite`, the ``--profile`` name (None when not given) and a
    ``progress(line)`` callback for progress lines. Unknown profile names raise
    :class:`lexibench.errors.LexibenchError`.

    Returns None when the plugin did nothing, else a dict that may hold the profile's
    evaluation plan: ``{"profile": name, "seeds": [...], "episodes": n}`` (used where the
    command line gives no ``--seeds`` / ``--episodes``).
    """


@hookspec
def register_ablation_variants(register):
    """Arm families ``lexibench ablate`` can add to an ablation, each behind an option of its own.

    ``register(option, arms, plot=None)``:

    - ``option``: a :class:`click.Option` added to ``lexibench ablate`` (e.g. ``--codebook-sizes``);
    - ``arms(ablation_arms, value)``: the :class:`lexibench.protocol.ArmConfig` list to add,
      given the ablation's own arms and the option's value (called only when the option is
      given; raise :class:`lexibench.errors.LexibenchError` when the value, or an ablation
      without the arm the family varies, does not fit);
    - ``plot(tables, run_dir, ablation_arms)``: after the run, the family's plot from the
      run's :class:`lexibench.report.Tables`; returns the path written, or None
      (``lexibench.report.success_curve`` draws one).
    """


@hookspec
def report_versions():
    """Versions of what the plugin depends on, for the run manifest's ``environment``
    (e.g. ``{"mani-skill": "3.0.1", "sapien": "3.0.3"}``); the core names no plugin's
    dependency. Return None or a dict of name -> version (None where not installed)."""
