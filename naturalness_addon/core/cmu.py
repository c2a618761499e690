"""The CMU skeleton as the thesis uses it: its 18 joints, the 26 feature groups and Table 4.1's 42 DOFs."""
from __future__ import annotations

#: The 18 joints of thesis §3.1, in the order of the 151-D feature vector.
JOINTS: tuple[str, ...] = (
    "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head",
    "rhumerus", "rradius", "rwrist", "lhumerus", "lradius", "lwrist",
    "rfemur", "rtibia", "rfoot", "lfemur", "ltibia", "lfoot",
)

#: Limbs of Fig. 3.1(b): name -> joints (the torso group also carries the root's 7 features).
LIMBS: dict[str, tuple[str, ...]] = {
    "right_arm": ("rhumerus", "rradius", "rwrist"),
    "left_arm": ("lhumerus", "lradius", "lwrist"),
    "right_leg": ("rfemur", "rtibia", "rfoot"),
    "left_leg": ("lfemur", "ltibia", "lfoot"),
    "head_neck": ("lowerneck", "upperneck", "head"),
    "torso_root": ("lowerback", "upperback", "thorax"),
}

#: The 26 feature groups: 18 joints, the root, 6 limbs and the full-body pose.
GROUPS: tuple[str, ...] = JOINTS + ("root",) + tuple(LIMBS) + ("full_body",)
#: CMU's hinges (one rx dof: elbows and knees) and the bones they hang from.
HINGE_PARENTS: dict[str, str] = {"rradius": "rhumerus", "lradius": "lhumerus", "rtibia": "rfemur", "ltibia": "lfemur"}

#: Table 4.1: (id, joint group, thesis joint name, CMU bone, dof), in pose-vector order. The thesis's
#: "forearm" is CMU's ``wrist`` (its only dof is the twist ry) and its "wrist" is CMU's ``hand`` rx.
TABLE_4_1: tuple[tuple[int, str, str, str, str], ...] = tuple(
    (i + 1, group, name, bone, dof)
    for i, (group, name, bone, dof) in enumerate(
        [("Torso", "Lower Back", "lowerback", d) for d in ("rx", "ry", "rz")]
        + [("Torso", "Upper Back", "upperback", d) for d in ("rx", "ry", "rz")]
        + [("Torso", "Thorax", "thorax", d) for d in ("rx", "ry", "rz")]
        + [("Head", "Lower Neck", "lowerneck", d) for d in ("rx", "ry", "rz")]
        + [("Head", "Upper Neck", "upperneck", d) for d in ("rx", "ry", "rz")]
        + [("Head", "Head", "head", d) for d in ("rx", "ry", "rz")]
        + [("Arm", "Right Shoulder", "rhumerus", d) for d in ("rx", "ry", "rz")]
        + [("Arm", "Right Elbow", "rradius", "rx"), ("Arm", "Right Forearm", "rwrist", "ry"),
           ("Arm", "Right Wrist", "rhand", "rx")]
        + [("Arm", "Left Shoulder", "lhumerus", d) for d in ("rx", "ry", "rz")]
        + [("Arm", "Left Elbow", "lradius", "rx"), ("Arm", "Left Forearm", "lwrist", "ry"),
           ("Arm", "Left Wrist", "lhand", "rx")]
        + [("Leg", "Right Hip", "rfemur", d) for d in ("rx", "ry", "rz")]
        + [("Leg", "Right Knee", "rtibia", "rx")]
        + [("Leg", "Right Ankle", "rfoot", d) for d in ("rx", "rz")]
        + [("Leg", "Left Hip", "lfemur", d) for d in ("rx", "ry", "rz")]
        + [("Leg", "Left Knee", "ltibia", "rx")]
        + [("Leg", "Left Ankle", "lfoot", d) for d in ("rx", "rz")]
    )
)
assert len(TABLE_4_1) == 42

#: The 30 bones every CMU ASF defines under :bonedata (with the root: 31 segments).
CMU_BONES: tuple[str, ...] = (
    "lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes", "rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes",
    "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head",
    "lclavicle", "lhumerus", "lradius", "lwrist", "lhand", "lfingers", "lthumb",
    "rclavicle", "rhumerus", "rradius", "rwrist", "rhand", "rfingers", "rthumb",
)
