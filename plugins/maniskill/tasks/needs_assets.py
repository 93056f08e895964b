"""ManiSkill tasks that need downloaded assets: registered so the simulator refuses them
with a clear reason instead of prompting for (or attempting) a download at run time.

**Task Description**
- OpenCabinetDrawer-v1: open a drawer of a PartNet-Mobility cabinet.
- TurnFaucet-v1: turn a PartNet-Mobility faucet's handle.
- PickSingleYCB-v1: pick up a YCB object and move it to a goal.
- PickClutterYCB-v1: pick one YCB object out of a cluttered pile.
- AssemblingKits-v1: insert a shape into its slot in a kit board.

**Randomizations**
As in ManiSkill (object instance, pose and goal); not exercised here.

**Success Conditions**
As in ManiSkill; not exercised here.

**Atomic-Action Sequence**
The intended sequences are recorded as ``phases`` for the dataset's phase-count prior;
no expert ships for them, since none can be run or checked without the assets. To use
one, download its assets (``python -m mani_skill.utils.download_asset <env id>``), then
give it an expert and drop ``unavailable``.
"""

from __future__ import annotations

from .base import MSTask, register_task

_PARTNET = "needs downloaded PartNet-Mobility assets (python -m mani_skill.utils.download_asset {env})"
_YCB = "needs downloaded YCB assets (python -m mani_skill.utils.download_asset {env})"

register_task(MSTask(
    sim_task="OpenCabinetDrawer-v1", env_id="OpenCabinetDrawer-v1",
    instruction="open the cabinet drawer",
    variations=("pull the drawer open", "slide the cabinet's drawer out"),
    unavailable=_PARTNET.format(env="OpenCabinetDrawer-v1"),
    phases=("approach", "grasp", "pull"),
))
register_task(MSTask(
    sim_task="TurnFaucet-v1", env_id="TurnFaucet-v1",
    instruction="turn the faucet handle",
    variations=("rotate the tap's handle", "turn on the faucet"),
    unavailable=_PARTNET.format(env="TurnFaucet-v1"),
    phases=("approach", "revolve-out"),
))
register_task(MSTask(
    sim_task="PickSingleYCB-v1", env_id="PickSingleYCB-v1",
    instruction="pick up the object and move it to the goal",
    variations=("grasp the item and bring it to the target position",),
    unavailable=_YCB.format(env="PickSingleYCB-v1"),
    phases=("approach", "grasp", "lift", "transfer"),
))
register_task(MSTask(
    sim_task="PickClutterYCB-v1", env_id="PickClutterYCB-v1",
    instruction="pick the target object out of the clutter",
    variations=("grasp the marked item from the pile and lift it",),
    unavailable=_YCB.format(env="PickClutterYCB-v1"),
    phases=("approach", "grasp", "lift", "transfer"),
))
register_task(MSTask(
    sim_task="AssemblingKits-v1", env_id="AssemblingKits-v1",
    instruction="insert the shape into its slot in the kit",
    variations=("put the piece into the matching hole of the board",),
    unavailable="needs downloaded assembling-kits assets (python -m mani_skill.utils.download_asset AssemblingKits-v1)",
    phases=("approach", "grasp", "lift", "transfer", "insert"),
))
