"""Shared parts of the light-bulb task (bulbs-doors family, docs/tasks/bulbs-doors.md).

A light bulb is an actor whose frame is at its glass sphere's centre: a sphere of
``sphere_radius`` and, below it, a cylindrical base (radius ``base_radius``, half length
``base_half``) that reaches ``BULB_OVERLAP`` into the sphere; a black stripe on the top
of the sphere (visual only) shows its turn. A collision-only upright cylinder of the
sphere's radius (``GRIP_HALF`` high each way) around its equator gives the flat finger
pads a vertical line of contact: on the bare sphere each pad touches one point, and
the bulb pivots about the line between them (measured: tilted 10-15 degrees in one
grasp in six, so its base jammed on the socket's wall).
"""

from __future__ import annotations

from .scene import UPRIGHT, box, cylinder, sphere

#: How far the bulb's base reaches into its sphere (metres).
BULB_OVERLAP = 0.006
#: Half height of the collision-only grip band around the sphere's equator.
GRIP_HALF = 0.01


def bulb_shapes(sphere_radius: float, base_radius: float, base_half: float, glass="white", metal="silver") -> list:
    """The shapes of a light bulb, its frame at the sphere's centre (see the module doc)."""
    zc = -sphere_radius - base_half + BULB_OVERLAP
    return [
        sphere(sphere_radius, (0, 0, 0), glass),
        cylinder(sphere_radius, GRIP_HALF, (0, 0, 0), glass, q=UPRIGHT, visual=False),
        cylinder(base_radius, base_half, (0, 0, zc), metal, q=UPRIGHT),
        box((0.6 * sphere_radius, 0.003, 0.002), (0, 0, sphere_radius - 0.003), "black", collision=False),
    ]


def bulb_bottom_offset(sphere_radius: float, base_half: float) -> float:
    """Height of a bulb's frame (its sphere's centre) above the bottom of its base."""
    return sphere_radius + 2 * base_half - BULB_OVERLAP
