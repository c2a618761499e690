"""A scoring result stored WITH the action (``Action.naturalness``), so it is saved in the .blend and comes
back on reopening: the verdict, the flagged bones with their scores and colours, the flagged frame ranges
(Blender frames), and what produced it (method, model folder, the armature it was read from).
"""
from __future__ import annotations

import json

import bpy
from bpy.props import (BoolProperty, CollectionProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)


def _select_bone(self, context):
    """Clicking a row of the bone list selects that bone (and makes it active) on the scored armature."""
    result = self.id_data.naturalness if isinstance(self.id_data, bpy.types.Action) else None
    if result is None or not (0 <= result.bone_index < len(result.bones)):
        return
    obj = bpy.data.objects.get(result.armature)
    name = result.bones[result.bone_index].name
    if obj is None or obj.type != "ARMATURE" or name not in obj.pose.bones:
        return
    for pose_bone in obj.pose.bones:
        pose_bone.select = pose_bone.name == name
    obj.data.bones.active = obj.data.bones[name]


def _go_to_range(self, context):
    """Clicking a row of the range list puts the playhead on that range's first frame."""
    scene = getattr(context, "scene", None)
    if scene is not None and 0 <= self.range_index < len(self.ranges):
        scene.frame_set(self.ranges[self.range_index].start)


class NaturalnessBoneScore(bpy.types.PropertyGroup):
    name: StringProperty(name="Bone", description="Blender bone")
    asf_bone: StringProperty(name="ASF Bone", description="CMU/ASF bone name the scorer used")
    score: FloatProperty(name="Score", description="Normalised score (lower is less natural)")
    colour: FloatVectorProperty(name="Colour", size=4, subtype="COLOR", min=0.0, max=1.0,
                                default=(1.0, 0.0, 0.0, 1.0))


class NaturalnessRange(bpy.types.PropertyGroup):
    start: IntProperty(name="Start", description="First flagged Blender frame")
    end: IntProperty(name="End", description="Last flagged Blender frame")
    score: FloatProperty(name="Score", description="Lowest window score in the range")
    bones: StringProperty(name="Bones", description="Bones named in the range, worst first (ASF names)")
    member: StringProperty(name="Member", description="The model member whose evidence the range rests on "
                                                      "('jump': a jump the Smooth Jumps operator can bridge)")
    why: StringProperty(name="Why", description="What gives the range away: the evidence of the member that "
                                                "flags it worst (a jump, a sliding foot, a joint's texture, a pose...)")


class NaturalnessResult(bpy.types.PropertyGroup):
    scored: BoolProperty(name="Scored", default=False)
    method: StringProperty(name="Method")
    models_dir: StringProperty(name="Models", subtype="DIR_PATH")
    armature: StringProperty(name="Armature", description="The object the action was scored on")
    source_kind: StringProperty(name="Source", description="imported: ASF armature; mapped: CMU-named bones")
    score: FloatProperty(name="Score")
    threshold: FloatProperty(name="Threshold")
    window_threshold: FloatProperty(name="Window Threshold")
    false_alarms: FloatProperty(name="False Alarms", default=0.0, subtype="FACTOR",
                                description="Share of the method's natural validation clips its thresholds fail "
                                            "(0: the method file's own thresholds)")
    natural: BoolProperty(name="Natural")
    group_scores: StringProperty(name="Group Scores", description="JSON: feature group -> normalised score")
    first_frame: IntProperty(name="First Frame")
    last_frame: IntProperty(name="Last Frame")
    curve_property: StringProperty(name="Curve Property", description="Armature custom property keyed per frame")
    notes: StringProperty(name="Notes", description="What to know about this verdict, one note per line")
    against: StringProperty(name="Compared With", description="The original action this one was compared with "
                                                              "(Compare With Original; empty: not compared)")
    against_worse: BoolProperty(name="Worse Than Original", default=False)
    against_text: StringProperty(name="Comparison", description="What the comparison found, in one line")
    bones: CollectionProperty(type=NaturalnessBoneScore)
    bone_index: IntProperty(name="Bone", default=-1, update=_select_bone)
    ranges: CollectionProperty(type=NaturalnessRange)
    range_index: IntProperty(name="Range", default=-1, update=_go_to_range)


def get(action):
    """The stored result of ``action`` (a NaturalnessResult), or None if it was never scored."""
    if action is None:
        return None
    result = getattr(action, "naturalness", None)
    return result if (result is not None and result.scored) else None


def store(action, result, source, *, obj, models_dir: str, colours: dict, curve_property: str) -> None:
    """Write a ``scoring.ScoreResult`` (its frames already Blender frames) onto ``action``."""
    stored = action.naturalness
    clear(action)
    stored.scored = True
    stored.method = result.method
    stored.models_dir = str(models_dir or "")
    stored.armature = obj.name
    stored.source_kind = source.kind
    stored.score = float(_finite(result.score))
    stored.threshold = float(result.threshold)
    stored.window_threshold = float(result.window_threshold)
    stored.false_alarms = float(result.false_alarms or 0.0)
    stored.natural = bool(result.natural)
    stored.group_scores = json.dumps({g: _finite(s) for g, s in result.models.items()})
    frames = result.frame_numbers
    stored.first_frame = int(frames[0]) if len(frames) else 0
    stored.last_frame = int(frames[-1]) if len(frames) else 0
    stored.curve_property = curve_property
    stored.notes = "\n".join(list(source.notes) + list(result.notes))
    named = {b["bone"]: b["score"] for b in result.flagged_bones}
    for asf_bone in colours:  # the coloured bones: flagged ones, or else the worst window's
        if asf_bone not in named:
            named[asf_bone] = min((w["score"] for w in result.windows if asf_bone in w["bones"]),
                                  default=result.window_threshold)
    for asf_bone, score in sorted(named.items(), key=lambda kv: kv[1]):
        _add_bone(stored, asf_bone, score, source, colours)
    for window in result.windows:
        _add_range(stored, window, window["score"], source, why=window.get("why", ""), member=window.get("member"))
    stored.bone_index = stored.range_index = -1  # none chosen: scoring leaves the playhead where it is


def _add_bone(stored, asf_bone: str, score: float, source, colours: dict) -> None:
    item = stored.bones.add()
    item.asf_bone = asf_bone
    item.name = source.blender_bone(asf_bone) or asf_bone
    item.score = float(_finite(score))
    item.colour = colours.get(asf_bone, (1.0, 0.0, 0.0, 1.0))


def _add_range(stored, window: dict, score: float, source, *, why: str, member) -> None:
    item = stored.ranges.add()
    item.start, item.end = int(window["start"]), int(window["end"])
    item.score = float(_finite(score))
    item.bones = ", ".join(source.blender_bone(b) or b for b in window["bones"])
    item.why = why
    item.member = member or ""


def store_comparison(action, comparison, source, *, colours: dict) -> None:
    """Write a ``compare.Comparison`` onto ``action``, already stored (``store``): its bones and frame ranges
    replace the action's own, so the lists show what the markers and colours show."""
    stored = action.naturalness
    stored.against, stored.against_worse = comparison.against, comparison.worse
    stored.against_text = comparison.text() + "".join(f" (note: {n})" for n in comparison.notes)
    stored.bones.clear()
    stored.ranges.clear()
    for b in comparison.bones:
        _add_bone(stored, b["bone"], b["drop"], source, colours)
    for window in comparison.windows:
        _add_range(stored, window, window["drop"], source, why=f"worse than {comparison.against}", member=None)
    stored.bone_index = stored.range_index = -1


def clear(action) -> None:
    stored = action.naturalness
    stored.bones.clear()
    stored.ranges.clear()
    stored.scored = False
    stored.natural = False
    stored.score = stored.threshold = stored.window_threshold = 0.0
    stored.group_scores = ""
    stored.notes = ""
    stored.against = stored.against_text = ""
    stored.against_worse = False
    stored.bone_index = stored.range_index = -1


def notes(stored) -> list[str]:
    """The stored verdict's notes (the source's mapping, then the scorer's)."""
    return [n for n in (stored.notes or "").split("\n") if n]


def group_scores(stored) -> dict[str, float]:
    try:
        return json.loads(stored.group_scores or "{}")
    except json.JSONDecodeError:
        return {}


def _finite(x: float) -> float:
    x = float(x)
    if x != x:
        return 0.0
    return max(min(x, 1e30), -1e30)


CLASSES = (NaturalnessBoneScore, NaturalnessRange, NaturalnessResult)
PROPERTIES = (("Action", "naturalness", PointerProperty(type=NaturalnessResult)),)
