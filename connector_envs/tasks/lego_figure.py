"""LEGO Person (Table 2: 9 parts, 8 steps, mortise-tenon only).

A minifigure with LEGO proportions (stud pitch 8 mm, stud 4.8 mm diameter x 1.7 mm): legs pinned into the
hips, hips stud into the torso's socket, arms pinned into the torso's shoulders, hands pinned into the arms,
head onto the torso's neck stud. All joints are press fits, modelled as mortise-tenon connections (stud /
socket and peg / hole pairs). Frame: x across the figure, y front (-) to back (+), z up, feet at z = 0.
"""

from __future__ import annotations

from ..parts import Box
from .builder import TaskBuilder, TaskDefinition

MM = 1e-3
PARAMETERS = {
    "stud_pitch": 8.0 * MM,
    "stud": {"diameter": 4.8 * MM, "height": 1.7 * MM},
    "pin": {"diameter": 3.2 * MM, "length": 3.0 * MM},
    "leg": (7.6 * MM, 8.0 * MM, 12.0 * MM),
    "hips": (15.6 * MM, 8.0 * MM, 4.8 * MM),
    "torso": (15.6 * MM, 8.0 * MM, 12.8 * MM),
    "arm": (4.4 * MM, 5.0 * MM, 10.0 * MM),
    "hand": (3.6 * MM, 3.6 * MM, 4.0 * MM),
    "head": (9.6 * MM, 9.6 * MM, 8.8 * MM),
    "shoulder_z": 26.0 * MM,
}


def build() -> TaskDefinition:
    p = PARAMETERS
    b = TaskBuilder("lego_figure", "LEGO Person", __doc__.strip(), parameters=p)
    stud, pin = p["stud"], p["pin"]
    half_pitch = p["stud_pitch"] / 2 - 0.1 * MM  # leg centres, as on a 2-wide brick
    lx, ly, lz = p["leg"]
    hx, hy, hz = p["hips"]
    tx, ty, tz = p["torso"]
    ax, ay, az = p["arm"]
    kx, ky, kz = p["hand"]
    ex, ey, ez = p["head"]
    z_hips, z_torso = lz, lz + hz
    z_head = z_torso + tz
    shoulder = p["shoulder_z"]
    arm_bottom = shoulder - az + 3.0 * MM

    for side, s in (("left", 1.0), ("right", -1.0)):
        b.part(f"leg_{side}", "Leg", [Box((0.0, 0.0, 0.0), (lx, ly, lz))], (s * half_pitch, 0.0, lz / 2))
        b.part(
            f"arm_{side}",
            f"Arm ({side})",
            [Box((0.0, 0.0, 0.0), (ax, ay, az))],
            (s * (tx / 2 + ax / 2), 0.0, arm_bottom + az / 2),
        )
        b.part(
            f"hand_{side}",
            "Hand",
            [Box((0.0, 0.0, 0.0), (kx, ky, kz))],
            (s * (tx / 2 + ax / 2), 0.0, arm_bottom - kz / 2),
        )
    b.part("hips", "Hips", [Box((0.0, 0.0, 0.0), (hx, hy, hz))], (0.0, 0.0, z_hips + hz / 2))
    b.part("torso", "Torso", [Box((0.0, 0.0, 0.0), (tx, ty, tz))], (0.0, 0.0, z_torso + tz / 2))
    b.part("head", "Head", [Box((0.0, 0.0, 0.0), (ex, ey, ez))], (0.0, 0.0, z_head + ez / 2))

    b.assembly(
        "lego_figure",
        "Minifigure",
        ["torso", "head", "arm_left_assembly", "arm_right_assembly", "lower_body"],
    )
    b.assembly("arm_left_assembly", "Left arm", ["arm_left", "hand_left"])
    b.assembly("arm_right_assembly", "Right arm", ["arm_right", "hand_right"])
    b.assembly("lower_body", "Lower body", ["hips", "leg_left", "leg_right"])
    b.equivalent("hand_left", "hand_right")
    b.equivalent("leg_left", "leg_right")

    up, down = (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)
    for side, s in (("left", 1.0), ("right", -1.0)):
        x_arm = s * (tx / 2 + ax / 2)
        b.mortise_tenon(
            (f"arm_{side}", f"hand_{side}"),
            hole=(f"arm_{side}", "wrist"),
            pin=(f"hand_{side}", "pin"),
            at=(x_arm, 0.0, arm_bottom),
            normal=down,
            size=pin["diameter"],
            length=pin["length"],
            style="peg",
        )
    for side, s in (("left", 1.0), ("right", -1.0)):
        b.mortise_tenon(
            ("hips", f"leg_{side}"),
            hole=("hips", f"hip_{side}"),
            pin=(f"leg_{side}", "pin"),
            at=(s * half_pitch, 0.0, z_hips),
            normal=down,
            size=pin["diameter"],
            length=pin["length"],
            style="peg",
        )
    b.mortise_tenon(
        ("torso", "head"),
        hole=("head", "socket"),
        pin=("torso", "neck"),
        at=(0.0, 0.0, z_head),
        normal=down,
        size=stud["diameter"],
        length=stud["height"],
        style="stud",
    )
    for side, s in (("left", 1.0), ("right", -1.0)):
        b.mortise_tenon(
            ("torso", f"arm_{side}_assembly"),
            hole=("torso", f"shoulder_{side}"),
            pin=(f"arm_{side}", "pin"),
            at=(s * tx / 2, 0.0, shoulder),
            normal=(s, 0.0, 0.0),
            size=pin["diameter"],
            length=pin["length"],
            style="peg",
        )
    b.mortise_tenon(
        ("torso", "lower_body"),
        hole=("torso", "waist"),
        pin=("hips", "stud"),
        at=(0.0, 0.0, z_torso),
        normal=down,
        size=stud["diameter"],
        length=stud["height"],
        style="stud",
    )
    # The stud on top of the head takes a hat or hair piece: a candidate attachment left free here.
    b.feature("head", "top_stud", "stud", (0.0, 0.0, z_head + ez), up, stud["diameter"], stud["height"])
    return b.build()
