"""The atomic-action vocabulary: the paper's 18 labels and their definitions.

One module that every room imports (the experts tag their keyframes with these labels, the
AtomAction dataset indexes them, the describer phrases them, the planners and the probe name
them); it imports nothing, so reading the vocabulary loads no simulator.
"""

#: The paper's 18 atomic-action types (Appendix "Atomic-Action Standard"), in its order.
ATOMIC_ACTIONS: tuple[str, ...] = (
    "approach", "grasp", "lift", "transfer", "rotate", "revolve-out", "revolve-in", "push",
    "flip-close", "place", "press", "hang", "insert", "flip-open", "pull", "slide",
    "pose-adjust", "wipe",
)

#: The paper's definition of each label (Appendix "Atomic-Action Standard"), sent to the
#: endpoint with every phase and the source of the templates' wording.
DEFINITIONS: dict[str, str] = {
    "approach": "The end effector moves toward a target object or contact site without making physical contact. "
                "Its orientation may change during the motion, and the phase ends at a preparatory pose for the "
                "next interaction.",
    "grasp": "From a pre-grasp pose, the end effector advances until contact and closes the gripper around the "
             "target object. The phase establishes a stable hold through friction or geometric constraint.",
    "lift": "While maintaining a stable grasp, the end effector moves the target object upward until it is fully "
            "separated from its initial support surface.",
    "transfer": "While maintaining a stable grasp after lift, the end effector carries the object from its current "
                "location toward a pre-placement pose near the target region.",
    "rotate": "While maintaining a stable grasp, the end effector changes the object's orientation through angular "
              "motion about an axis. The object's overall position remains approximately fixed unless a more "
              "specific interaction label applies.",
    "revolve-out": "The end effector applies tangential motion to a component constrained by a fixed axis, such as "
                   "a hinge, causing it to rotate outward and away from its closed or initial configuration.",
    "revolve-in": "The end effector applies tangential motion to a component constrained by a fixed axis, causing "
                  "it to rotate inward toward its closed configuration. Contact may be maintained without a grasp "
                  "when pushing is sufficient.",
    "push": "After contact is established, the end effector applies force away from itself along a constrained "
            "direction, producing translational or mechanically constrained displacement of the target object or "
            "mechanism.",
    "flip-close": "The end effector acts on a component that rotates about a predominantly horizontal hinge or "
                  "pivot, moving it downward from an open state until it reaches the closed configuration.",
    "place": "From a pre-placement pose, the end effector aligns and lowers a held object onto a target support or "
             "into a target region, establishing the intended final support relationship.",
    "press": "After establishing contact with a control or surface, the end effector applies a short displacement "
             "and controlled force along the contact normal, typically until a mechanical travel limit is reached.",
    "hang": "The end effector aligns an object's hook, loop, hole, or mounting feature with a fixed support and "
            "seats it so that the object remains suspended by that support.",
    "insert": "The end effector aligns a held object with a compatible hole, slot, or interface and advances it "
              "along the insertion axis until the intended geometric engagement is established.",
    "flip-open": "The end effector maintains contact with a lid, cover, flap, or similar component and rotates it "
                 "about a predominantly horizontal hinge or pivot from a closed state to an open state.",
    "pull": "While maintaining a stable grasp on an object or mechanism handle, the end effector moves toward "
            "itself along a constrained axis, opening, extending, or extracting the target.",
    "slide": "The end effector maintains a grasp or firm contact while moving an object or sliding mechanism along "
             "its constrained linear axis without lifting it from that constraint.",
    "pose-adjust": "The end effector performs a local correction to its pose or to the pose of a grasped object so "
                   "that the following interaction can proceed from a better-aligned configuration.",
    "wipe": "The end effector maintains continuous surface contact, directly or through a held tool, while sweeping "
            "across a region to produce a covering or cleaning motion.",
}
