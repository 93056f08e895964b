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
def register_planners(register):
    """Register planners (PLAN and MONITOR). Factories return a :class:`lexibench.interfaces.Planner`."""


@hookspec
def register_wrappers(register):
    """Register policy wrappers such as LexiconVLA. Factories return a :class:`lexibench.interfaces.Wrapper`."""


@hookspec
def register_commands(cli):
    """Add click commands to the ``lexibench`` group (e.g. ``demos``, ``train``)."""
