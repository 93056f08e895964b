"""The lexibench plugin for ManiSkill3 (entry point ``maniskill`` in group ``lexibench``).

Factories import their modules when called, so loading the plugin (``lexibench plugins``)
does not import mani_skill, sapien or torch.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl
from lexibench.options import lazy_factory


make_simulator = lazy_factory(f"{__package__}.simulator:ManiSkillSimulator",
                              "ManiSkill3 + SAPIEN scenes; keyframes executed by mplib (screw, then RRTConnect).")
make_random_policy = lazy_factory(f"{__package__}.random_policy:RandomPolicy",
                                  "Uniform random keyframes in the workspace (the floor).")


@hookimpl
def register_simulators(register):
    """Register the ``maniskill`` simulator."""
    register("maniskill", make_simulator)


@hookimpl
def register_backbones(register):
    """Register the reference backbones that need no training."""
    register("random", make_random_policy)
    # --- expert backbone: registered here by the experts module (one line) ---
    from .experts.policy import ExpertPolicy  # imports no simulator code (lazy in effect)
    register("expert", ExpertPolicy, "The task's scripted expert (privileged): the upper bound")


@hookimpl
def register_commands(cli):
    """Attach the plugin's click commands to the ``lexibench`` group."""
    # --- the `demos` command group is attached here ---
    from .demos import demos

    cli.add_command(demos)


@hookimpl
def report_versions():
    """The versions of this plugin's dependencies, for the run manifest."""
    from lexibench.store import package_version

    return {"mani-skill": package_version("mani-skill"), "sapien": package_version("sapien"), "mplib": package_version("mplib")}
