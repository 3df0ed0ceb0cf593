"""Joint-name maps from common rigs to SMPL-22, and automatic detection of which one a file uses.

A map sends each SMPL joint to a source joint name (or ``"<joint>/End Site"``), or to None when the
rig has no counterpart (such a joint follows its parent rigidly). Each entry may list candidates,
tried in order; the first the file has wins.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..errors import MotionFormatError, shown
from ..skeleton import JOINTS

Candidates = Sequence[str] | None


def _sided(table: dict[str, Candidates], left: str, right: str) -> dict[str, Candidates]:
    """Expand '{s}' in names to the rig's left/right spelling."""
    out: dict[str, Candidates] = {}
    for joint, cands in table.items():
        if "{side}" in joint:
            for side, tag in (("left", left), ("right", right)):
                out[joint.replace("{side}", side)] = None if cands is None else [c.replace("{s}", tag) for c in cands]
        else:
            out[joint] = cands
    return out


RIG_MAPS: dict[str, dict[str, Candidates]] = {
    # meojax's own BVH output (and any rig named like SMPL)
    "smpl": {j: [j] for j in JOINTS},
    "bandai": _sided({
        "pelvis": ["Hips"], "spine1": ["Spine"], "spine2": None, "spine3": ["Chest"],
        "neck": ["Neck"], "head": ["Head"],
        "{side}_hip": ["UpperLeg_{s}"], "{side}_knee": ["LowerLeg_{s}"], "{side}_ankle": ["Foot_{s}"],
        "{side}_foot": ["Toes_{s}"], "{side}_collar": ["Shoulder_{s}"], "{side}_shoulder": ["UpperArm_{s}"],
        "{side}_elbow": ["LowerArm_{s}"], "{side}_wrist": ["Hand_{s}"],
    }, "L", "R"),
    "cmu": _sided({
        "pelvis": ["Hips"], "spine1": ["LowerBack"], "spine2": ["Spine"], "spine3": ["Spine1"],
        "neck": ["Neck"], "head": ["Head"],
        "{side}_hip": ["{s}UpLeg"], "{side}_knee": ["{s}Leg"], "{side}_ankle": ["{s}Foot"],
        "{side}_foot": ["{s}ToeBase"], "{side}_collar": ["{s}Shoulder"], "{side}_shoulder": ["{s}Arm"],
        "{side}_elbow": ["{s}ForeArm"], "{side}_wrist": ["{s}Hand"],
    }, "Left", "Right"),
    # Mixamo names, with or without the "mixamorig:" prefix (stripped before matching)
    "mixamo": _sided({
        "pelvis": ["Hips"], "spine1": ["Spine"], "spine2": ["Spine1"], "spine3": ["Spine2"],
        "neck": ["Neck"], "head": ["Head"],
        "{side}_hip": ["{s}UpLeg"], "{side}_knee": ["{s}Leg"], "{side}_ankle": ["{s}Foot"],
        "{side}_foot": ["{s}ToeBase", "{s}Foot/End Site"], "{side}_collar": ["{s}Shoulder"],
        "{side}_shoulder": ["{s}Arm"], "{side}_elbow": ["{s}ForeArm"], "{side}_wrist": ["{s}Hand"],
    }, "Left", "Right"),
    # Blender's human metarig (Rigify names) and rigs exported from it
    "blender": _sided({
        "pelvis": ["pelvis", "hips", "spine"], "spine1": ["spine", "spine.001"], "spine2": ["spine.002"],
        "spine3": ["spine.003", "chest", "spine.001"], "neck": ["neck", "spine.004"],
        "head": ["head", "face", "spine.006"],
        "{side}_hip": ["thigh.{s}"], "{side}_knee": ["shin.{s}"], "{side}_ankle": ["foot.{s}"],
        "{side}_foot": ["toe.{s}", "foot.{s}/End Site"], "{side}_collar": ["shoulder.{s}"],
        "{side}_shoulder": ["upper_arm.{s}"], "{side}_elbow": ["forearm.{s}"],
        "{side}_wrist": ["hand.{s}", "forearm.{s}/End Site"],
    }, "L", "R"),
}

# Joints a rig must provide (others may be None and follow their parent).
REQUIRED = ("pelvis", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
            "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "head")


def _strip(name: str) -> str:
    return name.split(":")[-1]


def resolve_map(table: Mapping[str, Candidates], names: Sequence[str]) -> dict[str, str | None]:
    """Pick, for every SMPL joint, the first candidate present in `names` (each used once)."""
    present = {_strip(n): n for n in names}
    used: set[str] = set()
    out: dict[str, str | None] = {}
    # the pelvis and spine first so that "spine" goes to the lowest spine joint it can
    for joint in JOINTS:
        out[joint] = None
        for cand in table.get(joint) or ():
            if cand in present and cand not in used:
                out[joint] = present[cand]
                used.add(cand)
                break
    return out


def detect_map(path, names: Sequence[str], mapping: Mapping[str, str] | None = None) -> tuple[str, dict[str, str | None]]:
    """The SMPL map for a file's joint names: the user's `mapping` (SMPL name -> source name) if
    given, else the known rig that covers most joints. Raises if a required joint stays unmapped."""
    if mapping is not None:
        wrong = [j for j, v in mapping.items() if not (v is None or isinstance(v, str))]
        if wrong:
            raise MotionFormatError(path, f"the mapping gives {shown(wrong[0])} {shown(repr(mapping[wrong[0]]))}: "
                                    "each SMPL joint maps to a joint name of the file (a string), or null")
        unknown = [shown(j) for j in mapping if j not in JOINTS]
        if unknown:
            raise MotionFormatError(path, f"the mapping names {', '.join(unknown)}, which are not SMPL joints (see mj.JOINTS)")
        absent = [shown(v) for v in mapping.values() if v is not None and v not in names]
        if absent:
            raise MotionFormatError(path, f"the mapping names {', '.join(absent)}, which the file does not have")
        rig, resolved = "user", {j: mapping.get(j) for j in JOINTS}
    else:
        scored = []
        for rig, table in RIG_MAPS.items():
            resolved = resolve_map(table, names)
            scored.append((sum(resolved[j] is not None for j in REQUIRED), sum(v is not None for v in resolved.values()), rig, resolved))
        scored.sort(key=lambda s: (s[0], s[1]), reverse=True)
        _, _, rig, resolved = scored[0]
    missing = [j for j in REQUIRED if resolved[j] is None]
    if missing:
        raise MotionFormatError(
            path,
            f"cannot map the skeleton to SMPL-22: no joint found for {', '.join(missing)}; pass a mapping "
            "(Python: mj.load(path, mapping={'left_wrist': 'LHand', ...}); command line: --map map.json)",
        )
    return rig, resolved
