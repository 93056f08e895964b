"""Label data of the describer: the styles, the labels' nouns and default objects, the label
families the grammar branches on."""

from __future__ import annotations

from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS, DEFINITIONS

__all__ = ["DEFINITIONS", "LABELS", "STYLES", "NOUNS", "DEFAULT_OBJECT", "HELD_LABELS", "RELEASE_LABELS",
           "TOOL_LABELS", "CARRY_LABELS"]

#: The paper's eight description styles, in its order (Appendix "Prompt Templates").
STYLES: tuple[str, ...] = (
    "short", "clear", "object_focused", "goal_focused", "detailed", "abstract", "natural", "instructional",
)

#: The 18 atomic-action labels (:mod:`lexibench_plugins.maniskill.atomic_actions`).
LABELS: tuple[str, ...] = ATOMIC_ACTIONS

#: What each label is called as a noun, for the neighbour clauses ("after the lift").
NOUNS: dict[str, str] = {
    "approach": "approach", "grasp": "grasp", "lift": "lift", "transfer": "transfer", "rotate": "rotation",
    "revolve-out": "outward swing", "revolve-in": "inward swing", "push": "push", "flip-close": "closing flip",
    "place": "placement", "press": "press", "hang": "hanging", "insert": "insertion", "flip-open": "opening flip",
    "pull": "pull", "slide": "slide", "pose-adjust": "pose adjustment", "wipe": "wipe",
}

#: The generic noun phrase a label's templates use when the metadata names no object.
#: Each follows from the label's definition (a press acts on "a control", a flip on "a
#: hinged" component), so none invents an object.
DEFAULT_OBJECT: dict[str, str] = {
    "press": "the control", "revolve-out": "the hinged part", "revolve-in": "the hinged part",
    "flip-close": "the hinged part", "flip-open": "the hinged part", "pose-adjust": "the grasped object",
    "wipe": "the surface", "place": "the held object", "insert": "the held object", "hang": "the held object",
}

#: Labels whose definition has the object held throughout the phase.
HELD_LABELS = frozenset({"lift", "transfer", "rotate", "place", "insert", "pose-adjust"})
#: Labels that end the hold (the expert opens the gripper at the end of the phase).
RELEASE_LABELS = frozenset({"place", "hang", "insert"})
#: Labels where a held tool acts on another object: the object is the tool, the target the thing acted on.
TOOL_LABELS = frozenset({"push", "pull", "slide", "wipe", "approach", "press"})
#: Labels whose target is the region the held object is being brought to (looked ahead for).
CARRY_LABELS = frozenset({"transfer", "pose-adjust"})

#: Target nouns that take "into" rather than "onto" in a place phase (containers).
_CONTAINERS = frozenset({
    "bin", "cupboard", "safe", "hoop", "dustpan", "box", "drawer", "rack", "slot", "sorter", "basket", "bowl",
    "container", "shelf", "holder",
})
_ACRONYMS = {"usb": "USB"}
_ORDINAL_ADVERBS = {1: "again", 2: "a third time", 3: "a fourth time", 4: "a fifth time", 5: "a sixth time"}
_ORDINALS = {1: "second", 2: "third", 3: "fourth", 4: "fifth", 5: "sixth", 6: "seventh", 7: "eighth"}
