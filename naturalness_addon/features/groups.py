"""The 26 feature groups of thesis Fig. 3.1 as column indices into the 151-D feature vector.

Layout of the vector (see :mod:`.quaternion_features`): joint ``j`` of ``core.cmu.JOINTS`` owns columns
``8j .. 8j+3`` (its orientation quaternion) and ``8j+4 .. 8j+7`` (its velocity quaternion); the root owns
``144 .. 146`` (linear velocity in the root frame) and ``147 .. 150`` (angular velocity quaternion).

Besides the 26 ensemble groups there is ``"all"``: the whole 151-D vector, used by the single models.

Beyond the thesis, the dynamics members (``models.window_gaussian``) use two more kinds of group:
``"<joint>.dynamics"`` (the joint's 8 columns, judged by their window statistics) and the foot contact
groups ``"left_foot.contact"``/``"right_foot.contact"``, whose columns index the clip's contact rows
(``ClipFeatures.contacts``: height and horizontal speed of each toe), not the 151-D vector; and
``"<joint>.dynamics120"``, the same statistics at the capture rate, whose 16 columns are the joint's four
120 Hz orientation quaternions behind each 30 Hz row (``ClipFeatures.fine``; clips at 120 Hz only); and
``"<joint>.symmetry"`` (``humerus.symmetry``: ``rhumerus`` and ``lhumerus``), the orientation quaternions of a
joint and its mirror image, right then left, judged by whether one copies the other; and ``"body.flight"``,
the heights of the centre of mass and of the lowest foot point in columns 4-5 of the contact rows, judged by
whether flights fall with gravity (``features.ballistics``); and ``"<joint>.range"`` (knees and elbows), the
joint's orientation quaternion, judged by whether its hinge angle stays within the natural range
(``models.range_of_motion``), and ``"<joint>.twist"`` (shoulders and hips), the same about the bone's own
axis; and ``"body.resampling120"``, every joint's 16
capture-rate columns at once, judged by whether the whole body's acceleration floor carries the periodic
traces of a retiming (``features.resampling``; clips at 120 Hz only); and ``"<limb>.roughness"`` (arms and
legs), where the limb's three segments end in the pelvis's frame (``ClipFeatures.limb_ends``), judged by
whether the limb moves more roughly than natural motion at its speed (``features.roughness``); and
``"body.kinks120"``, how sharply the whole body's velocities step at each 120 Hz frame (``ClipFeatures.kinks``),
judged by whether they step more sharply than captured motion's do (``features.kinks``; clips at 120 Hz only).
"""
from __future__ import annotations

import numpy as np

from ..core.cmu import GROUPS, HINGE_PARENTS, JOINTS, LIMBS
from ..core.errors import NaturalnessError
from .kinks import PER_ROW as KINK_WIDTH
from .roughness import COLUMNS_PER_LIMB as ROUGHNESS_WIDTH
from .roughness import ROUGHNESS_LIMBS

N_FEATURES = 151
ROOT_COLUMNS = tuple(range(144, 151))
ALL = "all"


def joint_columns(joint: str, *, velocity: bool = True) -> tuple[int, ...]:
    j = JOINTS.index(joint)
    return tuple(range(8 * j, 8 * j + (8 if velocity else 4)))


def _build() -> dict[str, tuple[int, ...]]:
    columns: dict[str, tuple[int, ...]] = {joint: joint_columns(joint) for joint in JOINTS}
    columns["root"] = ROOT_COLUMNS
    for limb, joints in LIMBS.items():
        cols = tuple(c for joint in joints for c in joint_columns(joint))
        columns[limb] = cols + (ROOT_COLUMNS if limb == "torso_root" else ())
    columns["full_body"] = tuple(c for joint in JOINTS for c in joint_columns(joint, velocity=False))
    columns[ALL] = tuple(range(N_FEATURES))
    return columns


COLUMNS: dict[str, tuple[int, ...]] = _build()
assert tuple(COLUMNS)[:26] == GROUPS
DYNAMICS_SUFFIX = ".dynamics"
DYNAMICS_GROUPS: tuple[str, ...] = tuple(joint + DYNAMICS_SUFFIX for joint in JOINTS)
COLUMNS.update({joint + DYNAMICS_SUFFIX: joint_columns(joint) for joint in JOINTS})
FINE_SUFFIX = ".dynamics120"
FINE_RATE = 120.0  # Hz: the capture rate the fine groups see (4 capture frames per 30 Hz row)
FINE_GROUPS: tuple[str, ...] = tuple(joint + FINE_SUFFIX for joint in JOINTS)
#: The retiming check's group (``features.resampling``): the whole body at the capture rate.
RESAMPLING_GROUP = "body.resampling120"
#: The kink check's group (``features.kinks``): velocity steps of the whole body at the capture rate.
KINK_GROUP = "body.kinks120"
#: Foot contact groups -> columns of the contact rows (see ``features.dynamics.contact_rows``).
CONTACT_COLUMNS: dict[str, tuple[int, ...]] = {"left_foot.contact": (0, 1), "right_foot.contact": (2, 3)}
CONTACT_GROUPS: tuple[str, ...] = tuple(CONTACT_COLUMNS)
#: Symmetry groups (``features.dynamics.symmetry_statistics``): a joint and its mirror image, right then
#: left; their columns are the two joints' orientation quaternions.
SYMMETRY_SUFFIX = ".symmetry"
SYMMETRY_PAIRS: dict[str, tuple[str, str]] = {
    j[1:] + SYMMETRY_SUFFIX: (j, "l" + j[1:]) for j in JOINTS if j.startswith("r") and "l" + j[1:] in JOINTS}
SYMMETRY_GROUPS: tuple[str, ...] = tuple(SYMMETRY_PAIRS)
COLUMNS.update({g: joint_columns(r, velocity=False) + joint_columns(l, velocity=False)
                for g, (r, l) in SYMMETRY_PAIRS.items()})
#: Procedural-oscillation groups (``features.oscillation``): a limb's three joints' orientation quaternions.
OSCILLATION_SUFFIX = ".oscillation"
OSCILLATION_GROUPS: tuple[str, ...] = tuple(limb + OSCILLATION_SUFFIX for limb in LIMBS)
COLUMNS.update({limb + OSCILLATION_SUFFIX: tuple(c for j in joints for c in joint_columns(j, velocity=False))
                for limb, joints in LIMBS.items()})
#: Range-of-motion groups (``models.range_of_motion``): a hinge joint's orientation quaternion, judged by
#: whether its angle stays within the range natural motion reaches (knees and elbows).
RANGE_SUFFIX = ".range"
RANGE_JOINTS = tuple(HINGE_PARENTS)
RANGE_GROUPS: tuple[str, ...] = tuple(joint + RANGE_SUFFIX for joint in RANGE_JOINTS)
COLUMNS.update({joint + RANGE_SUFFIX: joint_columns(joint, velocity=False) for joint in RANGE_JOINTS})
#: Twist-range groups (``models.range_of_motion`` about the bone's own axis): a shoulder's or a hip's
#: orientation quaternion, judged by whether its twist about the upper arm or thigh stays within the range
#: natural motion reaches (a limb turned over, its elbow or knee bending the wrong way).
TWIST_SUFFIX = ".twist"
TWIST_JOINTS = ("lhumerus", "rhumerus", "lfemur", "rfemur")
TWIST_GROUPS: tuple[str, ...] = tuple(joint + TWIST_SUFFIX for joint in TWIST_JOINTS)
COLUMNS.update({joint + TWIST_SUFFIX: joint_columns(joint, velocity=False) for joint in TWIST_JOINTS})
#: The gravity check's group: columns of the contact rows (``features.ballistics.ground_rows`` after the toes').
FLIGHT_GROUP = "body.flight"
FLIGHT_COLUMNS = (4, 5)
#: Limb-roughness groups (``features.roughness``) -> columns of the limb-end rows (``ClipFeatures.limb_ends``):
#: how roughly a limb's elbow, wrist and hand (or knee, ankle and ball) move for their speed.
ROUGHNESS_SUFFIX = ".roughness"
ROUGHNESS_COLUMNS: dict[str, tuple[int, ...]] = {
    limb + ROUGHNESS_SUFFIX: tuple(range(i * ROUGHNESS_WIDTH, (i + 1) * ROUGHNESS_WIDTH))
    for i, limb in enumerate(ROUGHNESS_LIMBS)}
ROUGHNESS_GROUPS: tuple[str, ...] = tuple(ROUGHNESS_COLUMNS)
#: The leg whose bones a contact group describes.
CONTACT_LIMBS = {"left_foot.contact": "left_leg", "right_foot.contact": "right_leg"}


def _bones() -> dict[str, tuple[str, ...]]:
    bones: dict[str, tuple[str, ...]] = {joint: (joint,) for joint in JOINTS}
    bones["root"] = ("root",)
    for limb, joints in LIMBS.items():
        bones[limb] = tuple(joints) + (("root",) if limb == "torso_root" else ())
    bones["full_body"] = JOINTS
    bones[ALL] = JOINTS + ("root",)
    for joint in JOINTS:
        bones[joint + DYNAMICS_SUFFIX] = (joint,)
        bones[joint + FINE_SUFFIX] = (joint,)
    for joint in RANGE_JOINTS:
        bones[joint + RANGE_SUFFIX] = (joint,)
    for joint in TWIST_JOINTS:
        bones[joint + TWIST_SUFFIX] = (joint,)
    for group, limb in CONTACT_LIMBS.items():
        bones[group] = tuple(LIMBS[limb])
    bones.update(SYMMETRY_PAIRS)  # either side may be the copy: both are named
    for limb, joints in LIMBS.items():
        bones[limb + OSCILLATION_SUFFIX] = tuple(joints)
    for limb, joints in ROUGHNESS_LIMBS.items():
        bones[limb + ROUGHNESS_SUFFIX] = tuple(joints)
    bones[FLIGHT_GROUP] = JOINTS + ("root",)  # a clip's timing: the whole body
    bones[RESAMPLING_GROUP] = JOINTS + ("root",)
    bones[KINK_GROUP] = JOINTS + ("root",)
    return bones


#: ASF bone names each group describes ("root" is the AMC root segment).
BONES: dict[str, tuple[str, ...]] = _bones()


def group_level(group: str) -> int:
    """0 for a joint or the root (or a joint's dynamics, or a pair of mirror joints), 1 for a limb (or a foot's
    contacts), 2 for the full body (or all 151 features, or the flights' gravity)."""
    if group in JOINTS or group == "root" or group in DYNAMICS_GROUPS or group in FINE_GROUPS \
            or group in SYMMETRY_PAIRS or group in RANGE_GROUPS or group in TWIST_GROUPS:
        return 0
    if group in LIMBS or group in CONTACT_COLUMNS or group in OSCILLATION_GROUPS or group in ROUGHNESS_COLUMNS:
        return 1
    return 2


def mirror_group(group: str) -> str | None:
    """The same group on the other side of the body (``lfemur.dynamics`` and ``rfemur.dynamics``,
    ``left_foot.contact`` and ``right_foot.contact``), or None for the spine, the head and the full body."""
    joint, dot, suffix = group.partition(".")
    for a, b in (("left_", "right_"), ("right_", "left_"), ("l", "r"), ("r", "l")):
        if joint.startswith(a):
            other = b + joint[len(a):] + dot + suffix
            if other in COLUMNS or other in CONTACT_COLUMNS or other in FINE_GROUPS or other in ROUGHNESS_COLUMNS:
                return other
    return None


def is_oscillation(group: str) -> bool:
    return group in OSCILLATION_GROUPS


def is_contact(group: str) -> bool:
    return group in CONTACT_COLUMNS


def is_roughness(group: str) -> bool:
    """A limb's roughness (its inputs are ``ClipFeatures.limb_ends``, columns ``ROUGHNESS_COLUMNS``)."""
    return group in ROUGHNESS_COLUMNS


def is_flight(group: str) -> bool:
    return group == FLIGHT_GROUP


def row_columns(group: str) -> tuple[int, ...]:
    """The contact-row columns (``ClipFeatures.contacts``) a foot contact or the flight group reads."""
    return FLIGHT_COLUMNS if group == FLIGHT_GROUP else CONTACT_COLUMNS[group]


def is_range(group: str) -> bool:
    return group in RANGE_GROUPS


def is_twist(group: str) -> bool:
    return group in TWIST_GROUPS


def is_range_of_motion(group: str) -> bool:
    """A hinge's range or a shoulder's or hip's twist range (``models.range_of_motion``)."""
    return group in RANGE_GROUPS or group in TWIST_GROUPS


def is_symmetry(group: str) -> bool:
    return group in SYMMETRY_PAIRS


def is_fine(group: str) -> bool:
    """A capture-rate group (its inputs are ``ClipFeatures.fine``): a joint's dynamics, or the retiming check."""
    return group in FINE_GROUPS or group == RESAMPLING_GROUP


def is_kink(group: str) -> bool:
    """The kink check (its inputs are ``ClipFeatures.kinks``)."""
    return group == KINK_GROUP


def is_capture_rate(group: str) -> bool:
    """A group read from the 120 Hz frames, which clips at other rates lack: the fine groups and the kinks."""
    return is_fine(group) or is_kink(group)


def fine_joint(group: str) -> int:
    """The index into ``core.cmu.JOINTS`` of a capture-rate group's joint (not for ``RESAMPLING_GROUP``)."""
    return JOINTS.index(group[: -len(FINE_SUFFIX)])


def width(group: str) -> int:
    """How many input columns the group's members see."""
    if group in CONTACT_COLUMNS or group == FLIGHT_GROUP:
        return len(row_columns(group))
    if group in ROUGHNESS_COLUMNS:
        return ROUGHNESS_WIDTH
    if group == RESAMPLING_GROUP:
        return 16 * len(JOINTS)
    if group == KINK_GROUP:
        return KINK_WIDTH
    return 16 if group in FINE_GROUPS else len(columns(group))


def columns(group: str) -> np.ndarray:
    try:
        return np.asarray(COLUMNS[group], dtype=np.intp)
    except KeyError:
        raise NaturalnessError(f"expected a feature group among {', '.join(COLUMNS)}, found {group!r}") from None


def select(features: np.ndarray, group: str) -> np.ndarray:
    """The group's columns of ``features`` (..., 151)."""
    return np.asarray(features)[..., columns(group)]
