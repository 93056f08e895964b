"""The template grammar: eight descriptions of one phase, in the paper's eight styles, from
its context (label, object, target, neighbours), and the describer interface."""


from __future__ import annotations

import hashlib
import random
import re
from dataclasses import dataclass
from typing import Sequence

from lexibench.errors import LexibenchError

from .labels import (_ACRONYMS, _CONTAINERS, _ORDINAL_ADVERBS, _ORDINALS, CARRY_LABELS, DEFAULT_OBJECT,
                     HELD_LABELS, LABELS, NOUNS, RELEASE_LABELS, STYLES, TOOL_LABELS)


@dataclass(frozen=True)
class PhaseContext:
    """What the describer knows about one phase: its task, label, place in the task and objects.

    ``object`` is the manipulated object (what the gripper holds or contacts; for a tool
    phase the tool) and ``target`` the local target (a place phase's support, the thing a
    held tool pushes, where a transfer is heading); both are words from the task metadata
    ("red_cube" and "the red cube" both work) or empty when unknown. ``previous`` / ``next``
    are the neighbouring labels. ``same_label_indices`` (the phase indices in the task with
    this label, the paper's prompt field of that name) and ``occurrence`` (how many earlier
    phases had this label with the same objects and neighbours) tell repeated labels apart;
    :func:`phase_contexts` fills them.
    """

    task: str
    instruction: str
    label: str
    index: int
    count: int
    object: str = ""
    target: str = ""
    previous: str | None = None
    next: str | None = None
    variation: int = 0
    same_label_indices: tuple[int, ...] = ()
    occurrence: int = 0

    @property
    def repeated(self) -> bool:
        """Whether the label occurs more than once in the task."""
        return len(self.same_label_indices) > 1


# --------------------------------------------------------------------------------------
# object words


def object_words(name: str) -> str:
    """Task-metadata object name -> plain words: ``"red_cube"`` -> ``"red cube"``."""
    words = re.sub(r"[_\s]+", " ", str(name)).strip()
    words = re.sub(r"^(the|a|an)\s+", "", words, flags=re.IGNORECASE)
    return " ".join(_ACRONYMS.get(w.lower(), w) for w in words.split())


def noun_phrase(name: str) -> str:
    """``"red_cube"`` -> ``"the red cube"``; empty for an empty name."""
    words = object_words(name)
    return f"the {words}" if words else ""


def _plural(np_: str) -> bool:
    last = np_.split()[-1].lower() if np_ else ""
    return " and " in np_ or (last.endswith("s") and not last.endswith(("ss", "us", "is")))


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:] if s else s


def _sentence(s: str) -> str:
    s = re.sub(r"\s+", " ", s).strip().rstrip(".")
    s = re.sub(r"\s+,", ",", s)
    return _cap(s) + "."


# --------------------------------------------------------------------------------------
# the per-label phrase table
#
# Slots ({o} object NP, {t} target NP, {O}/{T} capitalised, {be}/{tbe} is|are, {it}/{its}
# pronouns of the object, {prep} onto|into):
#   imp / imp_t     imperative core without / with a target
#   ger / ger_t     gerund core
#   pas / pas_t     an object-first descriptive (passive) clause
#   goal / goal_t   the state the phase leaves (goal statement)
#   how             a manner phrase from the label's definition
#   until / until_t the completion criterion
#   abstract        object-free lines
#   nat / nat_t     conversational phrasing
# A "_t" list exists only for labels that use a target; it is used when the context has one.

_PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "approach": dict(
        imp=("approach {o}", "move toward {o}", "reach toward {o}", "bring the gripper up to {o}"),
        imp_t=("move {o} toward {t}", "bring {o} over to {t}", "approach {t} with {o} in hand"),
        ger=("approaching {o}", "moving toward {o}", "reaching toward {o}"),
        ger_t=("moving {o} toward {t}", "bringing {o} up to {t}"),
        pas=("{O} {be} approached without being touched", "{O} {be} where the gripper heads, stopping short of contact"),
        pas_t=("{O} {be} brought up to {t} without touching it", "{O} {be} moved toward {t}, short of contact"),
        goal=("the gripper is in a ready pose at {o}", "the gripper is poised just short of {o}"),
        goal_t=("{o} {be} poised at {t}, ready for the next interaction", "{o} {be} in a preparatory pose at {t}"),
        how=("without making contact, adjusting the orientation as needed",
             "stopping at a preparatory pose before any contact"),
        abstract=("Close the distance to the next contact site", "Move into position for the coming interaction",
                  "Set up a contact-free preparatory pose", "Reduce the gap to the interaction site without touching it"),
        nat=("head over to {o} but don't touch {it} yet", "move the hand up to {o}, stopping just short"),
        nat_t=("bring {o} over to {t}", "take {o} close to {t}"),
        until=('the gripper reaches a preparatory pose just short of {it}', 'the gripper hovers ready at {it}'),
        until_t=('{sub} {be} in a preparatory pose at {t}',),
        means=('by moving in without contact', 'by closing the distance without touching'),
    ),
    "grasp": dict(
        imp=("grasp {o}", "grip {o}", "take hold of {o}", "close the gripper on {o}"),
        ger=("grasping {o}", "gripping {o}", "taking hold of {o}"),
        pas=("{O} {be} grasped by the closing gripper", "{O} {be} gripped firmly between the fingers"),
        goal=("{o} {be} held securely", "a stable hold on {o} is established"),
        how=("advancing until contact and closing the fingers around {it}",
             "moving in to contact and shutting the gripper on {it}"),
        abstract=("Turn proximity into a stable hold", "Establish a secure grip through contact and closure",
                  "Lock onto the object with a closing grip", "Secure the object through friction and closure"),
        nat=("grab {o}", "close the fingers around {o}", "get a firm grip on {o}"),
        until=('the fingers close around {it} and hold {it} stably', '{sub} {be} held stably in the closed gripper'),
        means=('by closing the gripper', 'by closing the fingers after contact'),
    ),
    "lift": dict(
        imp=("lift {o}", "raise {o}", "lift {o} up"),
        ger=("lifting {o}", "raising {o}"),
        pas=("{O} {be} lifted clear of {its} support", "{O} {be} raised off the surface below"),
        goal=("{o} {be} fully separated from {its} support", "{o} {be} clear of {its} initial support"),
        how=("keeping the grasp stable while moving upward", "holding the grip and moving straight up"),
        abstract=("Break support contact with an upward move", "Convert the hold into vertical clearance",
                  "Raise the secured load off its support", "Gain height with the load held"),
        nat=("pick {o} up off the surface", "lift {o} up and clear of the surface"),
        until=('{sub} {be} fully off {its} support', '{sub} {be} clear of the surface below'),
        means=('by moving straight up', 'by raising the grip'),
    ),
    "transfer": dict(
        imp=("carry {o}", "move {o} across", "transport {o}"),
        imp_t=("carry {o} toward {t}", "move {o} over to {t}", "transport {o} to {t}"),
        ger=("carrying {o}", "transporting {o}"),
        ger_t=("carrying {o} toward {t}", "moving {o} over to {t}"),
        pas=("{O} {be} carried toward {its} pre-placement pose", "{O} {be} moved through the air while held"),
        pas_t=("{O} {be} carried over to {t}", "{O} {be} brought near {t} while held"),
        goal=("{o} {be} held at a pre-placement pose", "{o} {be} in position for the next interaction"),
        goal_t=("{o} {be} held close to {t}", "{o} {be} in position near {t}"),
        how=("keeping the grasp stable on the way", "holding the grip steady the whole way"),
        abstract=("Relocate the held load toward its destination", "Move a secured load between regions",
                  "Carry the grip across the workspace", "Bring the secured load near its destination"),
        nat=("bring {o} along", "carry {o} over"),
        nat_t=("bring {o} over near {t}", "take {o} across to {t}"),
        until=('{sub} {be} at the pre-placement pose',),
        until_t=('{sub} {be} held just short of {t}', '{sub} {be} right by {t}'),
        means=('by moving with the grip held steady', 'by carrying it while held'),
    ),
    "rotate": dict(
        imp=("rotate {o}", "turn {o}", "twist {o}"),
        ger=("rotating {o}", "turning {o}"),
        pas=("{O} {be} rotated about an axis while held", "{O} {be} turned in place"),
        goal=("{o} {be} reoriented", "{o} {be} at {its} new orientation"),
        how=("keeping {its} position roughly fixed while changing {its} orientation",
             "turning about an axis without moving {it} elsewhere"),
        abstract=("Change orientation while holding position", "Apply an angular motion to the held load", "Reorient the held load about one axis"),
        nat=("turn {o} around in the gripper", "give {o} a twist"),
        until=('the required orientation is reached', '{sub} {be} turned to the needed angle'),
        means=('by turning about an axis', 'by twisting in place'),
    ),
    "revolve-out": dict(
        imp=("swing {o} outward", "rotate {o} outward about {its} hinge", "swing {o} open"),
        ger=("swinging {o} outward", "rotating {o} outward"),
        pas=("{O} {be} swung outward about {its} fixed axis", "{O} {be} rotated away from {its} closed position"),
        goal=("{o} {be} swung out from {its} closed configuration", "{o} {be} rotated open"),
        how=("applying tangential motion around the fixed axis", "moving along the arc set by the hinge"),
        abstract=("Drive a hinged part outward along its arc", "Open a rotary constraint outward", "Rotate a constrained part away from its closed state"),
        nat=("swing {o} out", "swing {o} out on {its} hinge"),
        until=('{sub} {be} well away from {its} closed position',),
        means=('by swinging outward about the fixed axis',),
    ),
    "revolve-in": dict(
        imp=("swing {o} inward", "rotate {o} inward toward {its} closed position", "swing {o} shut"),
        ger=("swinging {o} inward", "rotating {o} inward"),
        pas=("{O} {be} swung inward about {its} fixed axis", "{O} {be} rotated back toward {its} closed position"),
        goal=("{o} {be} swung back to {its} closed configuration", "{o} {be} rotated shut"),
        how=("applying tangential motion around the fixed axis", "pushing along the arc set by the hinge"),
        abstract=("Drive a hinged part inward along its arc", "Return a rotary constraint to closed", "Rotate a constrained part back toward its closed state"),
        nat=("swing {o} back in", "push {o} around on {its} hinge until closed"),
        until=('{sub} {be} back in {its} closed configuration',),
        means=('by swinging inward about the fixed axis',),
    ),
    "push": dict(
        imp=("push {o}", "push {o} forward", "shove {o} along"),
        imp_t=("use {o} to push {t}", "push {t} with {o}"),
        ger=("pushing {o}", "shoving {o} along"),
        ger_t=("pushing {t} with {o}",),
        pas=("{O} {be} pushed away from the gripper", "{O} {be} displaced by a steady push"),
        pas_t=("{T} {tbe} pushed along by {o}", "{T} {tbe} driven forward with {o}"),
        goal=("{o} {be} displaced along the push direction", "{o} {be} pushed along {its} path"),
        goal_t=("{t} {tbe} pushed along by {o}",),
        how=("keeping contact and applying force away from the gripper",
             "driving along the constrained direction after contact"),
        abstract=("Transmit force outward through contact", "Displace the contacted body by pushing", "Drive the contacted body away along a constrained direction"),
        nat=("give {o} a push", "push {o} along"),
        nat_t=("nudge {t} along with {o}",),
        until=('{sub} {be} displaced along the push direction',),
        until_t=('{t} {tbe} displaced by {o}',),
        means=('with a steady push', 'by pushing after contact'),
    ),
    "flip-close": dict(
        imp=("flip {o} closed", "fold {o} down", "lower {o} shut"),
        ger=("flipping {o} closed", "folding {o} down"),
        pas=("{O} {be} rotated down about a horizontal hinge until closed", "{O} {be} folded shut"),
        goal=("{o} {be} closed", "{o} {be} down in {its} closed configuration"),
        how=("rotating {it} downward about the horizontal hinge", "swinging {it} down around {its} pivot"),
        abstract=("Fold a hinged cover down into closure", "Bring a horizontal hinge to its closed limit", "Lower a pivoting cover to its shut position"),
        nat=("flip {o} down shut", "fold {o} down until closed"),
        until=('{sub} {be} fully closed',),
        means=('by rotating down about the hinge',),
    ),
    "place": dict(
        imp=("place {o}", "set {o} down", "put {o} down"),
        imp_t=("place {o} {prep} {t}", "set {o} down {prep} {t}", "put {o} {prep} {t}"),
        ger=("placing {o}", "setting {o} down"),
        ger_t=("placing {o} {prep} {t}", "setting {o} down {prep} {t}"),
        pas=("{O} {be} set down on {its} support", "{O} {be} lowered into {its} final position"),
        pas_t=("{O} {be} lowered {prep} {t}", "{O} {be} placed {prep} {t}"),
        goal=("{o} {be} supported in {its} intended final position", "{o} {be} settled on {its} support"),
        goal_t=("{o} {be} resting {at} {t}", "{o} {be} supported by {t}"),
        how=("aligning {it} and lowering {it} from the pre-placement pose", "lowering {it} steadily into place"),
        abstract=("Hand the load over to its final support", "Establish the intended support relation by lowering", "Settle the held load onto a support"),
        nat=("set {o} down gently", "put {o} down"),
        nat_t=("lower {o} {prep} {t}", "pop {o} down {prep} {t}"),
        until=('{sub} {be} settled on {its} support',),
        until_t=('{sub} {be} supported by {t}', '{sub} {be} resting {at} {t}'),
        means=('by aligning and lowering', 'by lowering from the pre-placement pose'),
    ),
    "press": dict(
        imp=("press {o}", "push down on {o}", "press {o} in"),
        imp_t=("press {t} with {o}",),
        ger=("pressing {o}", "pushing down on {o}"),
        ger_t=("pressing {t} with {o}",),
        pas=("{O} {be} pressed to {its} travel limit", "{O} {be} depressed with a short, firm push"),
        pas_t=("{T} {tbe} pressed with {o}",),
        goal=("{o} {be} pressed down to {its} stop", "{o} {be} actuated"),
        goal_t=("{t} {tbe} pressed to {its} stop",),
        how=("applying a short, controlled force along the contact normal",
             "pushing straight along the contact direction"),
        abstract=("Actuate a control with a short normal push", "Drive a contact to its mechanical limit", "Apply a brief, firm normal force to a control"),
        nat=("give {o} a firm press", "push {o} in all the way"),
        nat_t=("press {t} in with {o}",),
        until=('{sub} {be} at {its} travel limit',),
        until_t=('{t} {tbe} at the travel limit',),
        means=('with a short push along the contact normal',),
    ),
    "hang": dict(
        imp=("hang {o}", "hang {o} up"),
        imp_t=("hang {o} on {t}", "seat {o} on {t}", "suspend {o} from {t}"),
        ger=("hanging {o}", "hanging {o} up"),
        ger_t=("hanging {o} on {t}", "seating {o} on {t}"),
        pas=("{O} {be} hung from {its} support", "{O} {be} left suspended from {its} support"),
        pas_t=("{O} {be} hung on {t}", "{O} {be} seated on {t}, left hanging"),
        goal=("{o} {be} suspended by {its} support",),
        goal_t=("{o} {be} hanging from {t}", "{o} {be} suspended from {t}"),
        how=("aligning {its} mounting feature with the support and seating {it}",
             "lining up {its} mounting feature with the support and letting {it} settle"),
        abstract=("Transfer the load onto a fixed hanging support", "Seat a mounting feature on a fixed support", "Leave the load suspended from a fixed support"),
        nat=("hang {o} up", "get {o} hanging from {its} support"),
        nat_t=("hang {o} up on {t}",),
        until=('{sub} {be} suspended by the support',),
        until_t=('{sub} {be} held up by {t}',),
        means=('by seating the mounting feature on the support',),
    ),
    "insert": dict(
        imp=("insert {o}", "fit {o} in"),
        imp_t=("insert {o} into {t}", "fit {o} into {t}", "seat {o} in {t}"),
        ger=("inserting {o}",),
        ger_t=("inserting {o} into {t}", "fitting {o} into {t}"),
        pas=("{O} {be} inserted along the insertion axis", "{O} {be} pushed home along {its} axis"),
        pas_t=("{O} {be} inserted into {t}", "{O} {be} pushed home into {t}"),
        goal=("{o} {be} fully engaged",),
        goal_t=("{o} {be} seated in {t}", "{o} {be} engaged with {t}"),
        how=("aligning {it} with the mating interface and advancing along the insertion axis",
             "advancing {it} straight along the insertion axis"),
        abstract=("Advance a held part into geometric engagement", "Mate two compatible interfaces along one axis", "Drive a held part along its insertion axis until engaged"),
        nat=("push {o} in",),
        nat_t=("push {o} into {t}", "slide {o} home into {t}"),
        until=('{sub} {be} fully engaged',),
        until_t=('{sub} {be} seated in {t}',),
        means=('by advancing along the insertion axis',),
    ),
    "flip-open": dict(
        imp=("flip {o} open", "lift {o} open", "swing {o} up"),
        ger=("flipping {o} open", "swinging {o} up"),
        pas=("{O} {be} rotated up about a horizontal hinge until open", "{O} {be} flipped open"),
        goal=("{o} {be} open", "{o} {be} up in {its} open configuration"),
        how=("keeping contact and rotating {it} upward about the horizontal hinge",
             "swinging {it} up around {its} pivot"),
        abstract=("Rotate a hinged cover up out of closure", "Open a horizontal hinge from its closed limit", "Raise a pivoting cover to its open position"),
        nat=("flip {o} up", "swing {o} up until open"),
        until=('{sub} {be} fully open',),
        means=('by rotating up about the hinge',),
    ),
    "pull": dict(
        imp=("pull {o}", "draw {o} toward the robot", "pull {o} back"),
        imp_t=("use {o} to pull {t}", "pull {t} back with {o}"),
        ger=("pulling {o}", "drawing {o} back"),
        ger_t=("pulling {t} back with {o}",),
        pas=("{O} {be} pulled toward the robot", "{O} {be} drawn back along {its} constrained axis"),
        pas_t=("{T} {tbe} pulled toward the robot by {o}", "{T} {tbe} drawn back with {o}"),
        goal=("{o} {be} drawn out toward the robot", "{o} {be} pulled back along {its} axis"),
        goal_t=("{t} {tbe} drawn toward the robot",),
        how=("holding the grip and moving back along the constrained axis", "drawing back along the constrained axis"),
        abstract=("Convert the secured grip into a pulling motion", "Draw a held mechanism back along its axis", "Draw a constrained target back toward the robot"),
        nat=("pull back on {o}", "tug {o} toward you"),
        nat_t=("drag {t} back with {o}",),
        until=('{sub} {be} drawn out along {its} axis',),
        until_t=('{t} {tbe} drawn back toward the robot',),
        means=('by drawing back along the axis', 'with a steady pull'),
    ),
    "slide": dict(
        imp=("slide {o}", "slide {o} along"),
        imp_t=("use {o} to slide {t}", "slide {t} along with {o}"),
        ger=("sliding {o}",),
        ger_t=("sliding {t} with {o}",),
        pas=("{O} {be} slid along {its} constrained axis", "{O} {be} moved along without being lifted"),
        pas_t=("{T} {tbe} slid along by {o}", "{T} {tbe} dragged along with {o}"),
        goal=("{o} {be} displaced along a straight line",),
        goal_t=("{t} {tbe} displaced along by {o}",),
        how=("keeping firm contact and moving along the line without lifting",
             "staying in contact along the constrained axis"),
        abstract=("Translate along a constraint without breaking contact", "Keep contact while moving in a straight line", "Move along a linear constraint while keeping contact"),
        nat=("drag {o} along",),
        nat_t=("drag {t} along with {o}",),
        until=('{sub} {be} at the end of {its} slide',),
        until_t=('{t} {tbe} at the end of the slide',),
        means=('by sliding along the constrained axis',),
    ),
    "pose-adjust": dict(
        imp=("adjust the pose of {o}", "realign {o}", "fine-tune the orientation of {o}"),
        imp_t=("align {o} with {t}", "line {o} up with {t}"),
        ger=("realigning {o}", "adjusting the pose of {o}"),
        ger_t=("aligning {o} with {t}",),
        pas=("{O} {be} realigned with a small correction", "{O} {be} nudged into a better-aligned pose"),
        pas_t=("{O} {be} lined up with {t}", "{O} {be} brought into alignment with {t}"),
        goal=("{o} {be} well aligned for the next interaction",),
        goal_t=("{o} {be} aligned with {t}",),
        how=("making a small local correction to the pose", "correcting the alignment by a small amount"),
        abstract=("Apply a small corrective reorientation", "Refine alignment before the next contact", "Make a local pose correction for a better-aligned start"),
        nat=("straighten {o} up a little", "tweak the angle of {o}"),
        nat_t=("line {o} up with {t}",),
        until=('{sub} {be} properly aligned',),
        until_t=('{sub} {be} aligned with {t}',),
        means=('with a small local correction',),
    ),
    "wipe": dict(
        imp=("wipe {o}", "sweep across {o}"),
        imp_t=("wipe {t} with {o}", "use {o} to sweep across {t}", "sweep {t} with {o}"),
        ger=("wiping {o}", "sweeping across {o}"),
        ger_t=("wiping {t} with {o}", "sweeping {t} with {o}"),
        pas=("{O} {be} swept in continuous contact", "{O} {be} wiped in one continuous pass"),
        pas_t=("{T} {tbe} swept with {o}", "{T} {tbe} wiped using {o}"),
        goal=("the sweep over {o} is complete", "{o} {be} covered by the wiping motion"),
        goal_t=("the sweep over {t} is complete", "{t} {tbe} covered by the sweep of {o}"),
        how=("keeping continuous surface contact throughout the sweep", "staying in contact while sweeping across"),
        abstract=("Cover a region with a contact-maintaining sweep", "Sweep continuously across a surface", "Maintain surface contact across a sweeping path"),
        nat=("give {o} a wipe",),
        nat_t=("sweep {t} with {o}",),
        until=('the sweep has covered {it}',),
        until_t=('the sweep has covered {t}',),
        means=('with a continuous sweep', 'by sweeping in contact'),
    ),
}


def _rng(seed: int, ctx: PhaseContext, style: str, attempt: int) -> random.Random:
    # hashlib, not hash(): Python salts str hashes per process and the output must be reproducible
    key = f"{seed}|{ctx.task}|{ctx.variation}|{ctx.index}|{ctx.label}|{style}|{attempt}"
    return random.Random(int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big"))


class _Phase:
    """The filled slots of one phase: object words, pronouns and the label's phrase table."""

    def __init__(self, ctx: PhaseContext):
        if ctx.label not in _PHRASES:
            raise LexibenchError(f"unknown atomic-action label {ctx.label!r} (one of: {', '.join(LABELS)})")
        self.ctx = ctx
        self.phrases = _PHRASES[ctx.label]
        o = noun_phrase(ctx.object) or DEFAULT_OBJECT.get(ctx.label, "the object")
        t = noun_phrase(ctx.target)
        if t == o:  # a target equal to the object adds nothing ("place the cup onto the cup")
            t = ""
        self.has_target = bool(t) and "imp_t" in self.phrases
        plural_o, plural_t = _plural(o), _plural(t)
        last_t = t.split()[-1].lower() if t else ""
        self.slots = {
            "o": o, "O": _cap(o), "t": t, "T": _cap(t),
            "be": "are" if plural_o else "is", "tbe": "are" if plural_t else "is",
            "it": "them" if plural_o else "it", "its": "their" if plural_o else "its",
            "prep": "into" if last_t in _CONTAINERS else "onto", "at": "in" if last_t in _CONTAINERS else "on",
            "sub": "they" if plural_o else "it",
        }

    def pick(self, rng: random.Random, slot: str) -> str:
        """A random alternative of ``slot`` (its target form when the phase has a target), filled."""
        options = self.phrases.get(slot + "_t") if self.has_target and slot + "_t" in self.phrases else None
        options = options or self.phrases[slot]
        return rng.choice(options).format(**self.slots)

    # the phase-context pieces ------------------------------------------------------
    def same_prev(self) -> bool:
        return self.ctx.previous == self.ctx.label

    def same_next(self) -> bool:
        return self.ctx.next == self.ctx.label

    def ordinal_adverb(self) -> str:
        k = self.ctx.occurrence
        return _ORDINAL_ADVERBS.get(k, f"once more (repetition {k + 1})") if k > 0 else ""

    def ordinal_noun(self) -> str:
        """``"the third approach"``: the phase's rank among same-label phases of the task."""
        idx = self.ctx.same_label_indices
        if len(idx) < 2 or self.ctx.index not in idx:
            return ""
        r = idx.index(self.ctx.index)
        rank = "first" if r == 0 else ("final" if r == len(idx) - 1 else _ORDINALS.get(r, f"{r + 1}th"))
        return f"the {rank} {NOUNS[self.ctx.label]}"

    def after(self, rng: random.Random) -> str:
        p = self.ctx.previous
        if not p:
            return ""
        n = NOUNS[p]
        if p == self.ctx.label:
            return rng.choice((f"after the preceding {n}", f"following the earlier {n}"))
        return rng.choice((f"after the {n}", f"following the {n}", f"once the {n} is done"))

    def before(self, rng: random.Random) -> str:
        nx = self.ctx.next
        if not nx:
            return rng.choice(("to finish the task", "as the final step")) if self.ctx.count > 1 else ""
        n = NOUNS[nx]
        if nx == self.ctx.label:
            return rng.choice((f"ahead of a second {n}", f"before another {n}"))
        return rng.choice((f"ready for the {n}", f"to set up the {n}", f"before the {n}"))

    def core(self, rng: random.Random) -> str:
        """The imperative core, with continuation wording when a neighbour shares the label."""
        if self.ctx.repeated and self.same_prev():
            return rng.choice(("continue ", "keep ", "go on ")) + self.pick(rng, "ger")
        if self.ctx.repeated and self.same_next():
            return rng.choice(("begin ", "start ")) + self.pick(rng, "ger")
        return self.pick(rng, "imp")


def _short(ph: _Phase, rng: random.Random) -> str:
    text = ph.core(rng)
    if ph.ctx.repeated:
        adv = ph.ordinal_adverb()
        if adv:
            text += " " + adv
        elif not (ph.same_prev() or ph.same_next()):
            text += f" ({ph.ordinal_noun().removeprefix('the ')})"
    return _sentence(text)


def _clear(ph: _Phase, rng: random.Random) -> str:
    adv = ph.ordinal_adverb() if ph.ctx.repeated else ""
    text = f"{ph.core(rng)}{' ' + adv if adv else ''}, {ph.pick(rng, 'how')}"
    if ph.ctx.repeated:
        text += ", " + (ph.before(rng) or ph.after(rng))
    return _sentence(text)


def _object_focused(ph: _Phase, rng: random.Random) -> str:
    if rng.random() < 0.3:  # a second object-first frame: the object, then the state it is left in
        subject = ph.slots["T"] if ph.has_target and ph.ctx.label in TOOL_LABELS - {"approach"} else ph.slots["O"]
        be = ph.slots["tbe"] if subject == ph.slots["T"] else ph.slots["be"]
        text = f"{subject} {be} the focus of this {NOUNS[ph.ctx.label]}; by its end, {ph.pick(rng, 'goal')}"
    else:
        text = ph.pick(rng, "pas")
    if ph.ctx.repeated:
        extra = ph.after(rng) or ph.before(rng)
        rank = ph.ordinal_noun()
        text += f", {extra}" + (f" ({rank})" if rank else "")
    return _sentence(text)


def _goal_focused(ph: _Phase, rng: random.Random) -> str:
    goal = ph.pick(rng, "goal")
    form = rng.randrange(3)
    if form == 0:
        text = f"Goal: {goal}, reached {ph.pick(rng, 'means')}"
    elif form == 1:
        text = f"The aim of this phase is that {goal}"
    else:
        text = f"Make sure {goal} {ph.pick(rng, 'means')}"
    if ph.ctx.repeated:
        text += ", " + (ph.before(rng) or ph.after(rng))
        rank = ph.ordinal_noun()
        if rank:
            text += f" ({rank})"
    return _sentence(text)


def _detailed(ph: _Phase, rng: random.Random) -> str:
    lead = ph.after(rng)
    held = ph.ctx.label in HELD_LABELS or (ph.has_target and ph.ctx.label in TOOL_LABELS)
    if held:
        hold = rng.choice(("with {o} held in the gripper", "keeping {o} in a stable grasp")).format(**ph.slots)
        lead = f"{lead}, {hold}" if lead else hold
    body = f"{ph.core(rng)}, {ph.pick(rng, 'how')}"
    tail = ph.before(rng)
    text = f"{_cap(lead)}, {body}" if lead else body
    if tail:
        text += f", {tail}"
    rank = ph.ordinal_noun() if ph.ctx.repeated else ""
    if rank:
        text += f"; this is {rank} of the task"
    return _sentence(text)


def _abstract(ph: _Phase, rng: random.Random) -> str:
    text = rng.choice(ph.phrases["abstract"])
    if ph.ctx.repeated:
        nx = ph.ctx.next
        text += f" as {ph.ordinal_noun()}"
        text += f", leading into the {NOUNS[nx]}" if nx else ", closing the sequence"
    return _sentence(text)


def _natural(ph: _Phase, rng: random.Random) -> str:
    opener = rng.choice(("now ", "next, ", "go ahead and ", "okay, ", ""))
    if ph.ctx.repeated and ph.same_prev():
        opener = rng.choice(("keep going: ", "carry on: "))
    text = opener + ph.pick(rng, "nat")
    if ph.ctx.repeated:
        adv = ph.ordinal_adverb()
        if adv:
            text += f" {adv}"
        after = ph.after(rng)
        if after and not ph.same_prev():
            text += f" {after}"
        elif ph.ctx.next:
            text += f", then on to the {NOUNS[ph.ctx.next]}"
    return _sentence(text)


def _instructional(ph: _Phase, rng: random.Random) -> str:
    until = ph.pick(rng, "until")
    core = ph.pick(rng, "imp")
    if ph.ctx.previous and (ph.ctx.repeated or rng.random() < 0.5):
        prefix = f"{_cap(ph.after(rng))}, "
    else:
        prefix = ""
    text = f"{prefix}{core} until {until}"
    if ph.ctx.repeated:
        nx = ph.ctx.next
        text += f", then stop for the {NOUNS[nx]}" if nx else ", then stop"
        rank = ph.ordinal_noun()
        if rank:
            text += f" ({rank})"
    return _sentence(text)


_BUILDERS = {
    "short": _short, "clear": _clear, "object_focused": _object_focused, "goal_focused": _goal_focused,
    "detailed": _detailed, "abstract": _abstract, "natural": _natural, "instructional": _instructional,
}


def describe_phase(ctx: PhaseContext, seed: int = 0) -> dict[str, str]:
    """The eight descriptions (``STYLES`` order) of one phase from the template grammar.

    Deterministic given ``ctx`` and ``seed``; different seeds pick different alternatives.
    The eight are pairwise different (a style whose pick repeats an earlier style's text is
    drawn again). Raises :class:`LexibenchError` for an unknown label.
    """
    ph = _Phase(ctx)
    out: dict[str, str] = {}
    seen: set[str] = set()
    for style in STYLES:
        text = ""
        for attempt in range(12):
            text = _BUILDERS[style](ph, _rng(seed, ctx, style, attempt))
            if text.lower() not in seen:
                break
        else:  # every alternative collided: make the form itself differ (never seen in the library)
            text = _sentence(f"{text.rstrip('.')} ({style.replace('_', ' ')})")
        seen.add(text.lower())
        out[style] = text
    return out


# --------------------------------------------------------------------------------------
# a task's phases


def phase_contexts(task: str, instruction: str, labels: Sequence[str], objects: Sequence[str],
                   targets: Sequence[str] | None = None, variation: int = 0) -> list[PhaseContext]:
    """One :class:`PhaseContext` per phase of a task, from its label and object sequences.

    ``objects`` are the task metadata's per-phase objects (``MSTask.phase_objects``, a demo's
    ``objects``), which name what each phase acts on: for a place phase that is the support
    ("hoop"), for a tool's push the pushed thing. When ``targets`` is None they are split
    into object and target with the hold the label sequence implies: a grasp starts holding
    its object, a place / hang / insert ends the hold; a phase whose metadata object differs
    from the held one gets the held object as ``object`` and its own as ``target``; a
    transfer or pose-adjust gets the target of the next phase that names a different object
    while the hold lasts. Given ``targets``, objects and targets are used as they are.
    """
    labels = [str(x) for x in labels]
    objects = ["" if o is None else str(o) for o in objects] or [""] * len(labels)  # none recorded: unknown
    if len(objects) != len(labels):
        raise LexibenchError(f"task {task!r}: {len(labels)} phase labels but {len(objects)} phase objects")
    if targets is not None and len(targets) != len(labels):
        raise LexibenchError(f"task {task!r}: {len(labels)} phase labels but {len(targets)} phase targets")
    for lab in labels:
        if lab not in _PHRASES:
            raise LexibenchError(f"task {task!r}: unknown atomic-action label {lab!r} (one of: {', '.join(LABELS)})")
    n = len(labels)
    if targets is not None:
        pairs = [(objects[i], "" if targets[i] is None else str(targets[i])) for i in range(n)]
    else:
        pairs = []
        held = ""
        raw = [object_words(o) for o in objects]
        for i, lab in enumerate(labels):
            if lab == "grasp" and raw[i]:
                held = raw[i]
            o, t = raw[i], ""
            if held and raw[i] and raw[i] != held and (lab in RELEASE_LABELS or lab in TOOL_LABELS
                                                      or lab in CARRY_LABELS):
                o, t = held, raw[i]
            elif held and lab in CARRY_LABELS:
                for j in range(i + 1, n):
                    if labels[j] == "grasp":
                        break
                    if raw[j] and raw[j] != held:
                        t = raw[j]
                        break
                    if labels[j] in RELEASE_LABELS:
                        break
            pairs.append((o, t))
            if lab in RELEASE_LABELS:
                held = ""
    keys = []
    out = []
    for i, lab in enumerate(labels):
        prev = labels[i - 1] if i > 0 else None
        nxt = labels[i + 1] if i + 1 < n else None
        key = (lab, object_words(pairs[i][0]), object_words(pairs[i][1]), prev, nxt)
        out.append(PhaseContext(
            task=str(task), instruction=str(instruction or ""), label=lab, index=i, count=n,
            object=pairs[i][0], target=pairs[i][1], previous=prev, next=nxt, variation=int(variation),
            same_label_indices=tuple(j for j, x in enumerate(labels) if x == lab), occurrence=keys.count(key),
        ))
        keys.append(key)
    return out


def describe_task(task: str, instruction: str, labels: Sequence[str], objects: Sequence[str],
                  targets: Sequence[str] | None = None, variation: int = 0, seed: int = 0) -> list[dict[str, str]]:
    """The eight template descriptions of every phase of a task (see :func:`phase_contexts`)."""
    return [describe_phase(c, seed=seed) for c in phase_contexts(task, instruction, labels, objects, targets, variation)]


class TemplateDescriber:
    """The template grammar behind the describer interface (:func:`make_describer`)."""

    kind = "templates"

    def describe_task(self, task: str, instruction: str, labels: Sequence[str], objects: Sequence[str],
                      targets: Sequence[str] | None = None, variation: int = 0,
                      seed: int = 0) -> tuple[list[dict[str, str]], str]:
        """``(descriptions, "templates")``."""
        return describe_task(task, instruction, labels, objects, targets, variation, seed), "templates"


def make_describer(kind: str = "auto"):
    """A describer: ``"templates"``, ``"endpoint"`` (needs ``LEXIBENCH_LLM_BASE_URL`` or
    ``OPENAI_BASE_URL``) or ``"auto"`` (the endpoint when ``LEXIBENCH_LLM_BASE_URL`` is set, else
    templates).

    Both have ``describe_task(task, instruction, labels, objects, targets=None, variation=0,
    seed=0) -> (descriptions, source)``.
    """
    from ..llm import EndpointDescriber, endpoint_configured

    if kind == "templates":
        return TemplateDescriber()
    if kind == "endpoint":
        return EndpointDescriber()
    if kind == "auto":
        return EndpointDescriber() if endpoint_configured() else TemplateDescriber()
    raise LexibenchError(f"unknown describer {kind!r} (templates, endpoint or auto)")
