"""ManiSkill's trajectory replay with lexibench's tasks registered.

    python -m lexibench_plugins.maniskill.replay --traj-path DEMOS/pick_cube.h5 [OPTIONS]

takes every option of ``python -m mani_skill.trajectory.replay_trajectory`` (``-o rgbd``
to render per-step observations, ``-c pd_ee_delta_pose`` to convert the control mode,
``--save-traj``, ``--use-env-states``, ``--count N``, ``-n`` processes, ...): it registers
lexibench's ManiSkill tasks (in this process and in the processes ``-n`` spawns), then runs
ManiSkill's own replay. ``--reward-mode`` defaults to ``none`` (lexibench's tasks judge
success, most define no dense reward). In Python, ``import lexibench_plugins.maniskill.replay``
(or :func:`register_tasks`) registers the tasks for ``gym.make`` and
``ManiSkillTrajectoryDataset`` the same way.
"""
from __future__ import annotations

import sys


def register_tasks() -> None:
    """Register ManiSkill's built-in envs and every lexibench task with ManiSkill and gymnasium."""
    import mani_skill.envs  # noqa: F401  (ManiSkill's own envs)

    from .tasks import load_all

    load_all()


# at import, so that the processes `-n` spawns (which import this module as their main) know the tasks
register_tasks()


def main(argv: list[str] | None = None) -> None:
    """Parse ManiSkill's replay options from ``argv`` and replay."""
    from mani_skill.trajectory import replay_trajectory

    args = replay_trajectory.parse_args(sys.argv[1:] if argv is None else argv)
    if args.reward_mode is None:
        args.reward_mode = "none"
    replay_trajectory.main(args)


if __name__ == "__main__":
    import multiprocessing

    multiprocessing.set_start_method("spawn")  # as ManiSkill's replay does
    main()
