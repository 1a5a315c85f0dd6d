"""The six controlled joints, in the paper's gain order (Section IV-A).

Gains given as lists follow this order. Files and logs name joints (``q_lhp``), they never rely
on column order. Signs: hip pitch + = flexion (thigh forward), knee pitch + = flexion,
hip roll + = abduction.
"""

JOINTS: tuple[str, ...] = ("lhp", "lkp", "rhp", "rkp", "rhr", "lhr")
N_JOINTS = len(JOINTS)

JOINT_LONG_NAMES: dict[str, str] = {
    "lhp": "left hip pitch",
    "lkp": "left knee pitch",
    "rhp": "right hip pitch",
    "rkp": "right knee pitch",
    "rhr": "right hip roll",
    "lhr": "left hip roll",
}

# Index of each joint in the paper's order.
INDEX: dict[str, int] = {j: i for i, j in enumerate(JOINTS)}


def columns(prefix: str) -> list[str]:
    """Column names ``<prefix>_<joint>`` in joint order, e.g. ``columns("q")``."""
    return [f"{prefix}_{j}" for j in JOINTS]
