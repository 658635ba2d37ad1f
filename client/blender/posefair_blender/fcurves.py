"""The F-curves the operator smooths, as posefair tracks, and the smoothed values written back.

A body is a selected object (object mode) or a selected pose bone (an armature in pose mode).
Each body gives up to two tracks: its location curves as positions and its rotation curves as
orientations (quaternion curves as they are, Euler curves through rotations.py). A track's
frames are the union of its curves' key frames in the range; a curve without a key at such a
frame is read there by evaluating it. Only existing keys are written, each moved with its
handles, so key counts, frames and interpolation stay as they were; pinned keys are not written.
"""
import dataclasses
from typing import List, Optional

import numpy as np

from . import rotations

LOCATION = "location"


@dataclasses.dataclass
class Group:
    """The curves of one track: a body's location, or its rotation in one rotation mode."""

    name: str                 # the track's name: "Object/location", "Rig:Bone/rotation"
    curves: List[object]      # per component (None where the component has no curve)
    defaults: List[float]     # each component's value where it has no curve
    kind: str                 # "location", "quaternion" or "euler"
    order: str = ""           # the Euler order ('XYZ', ...) for kind "euler"
    frames: Optional[np.ndarray] = None  # the track's frames (Blender frame numbers)
    pinned: Optional[np.ndarray] = None  # indices into frames of selected keys


def _owner_groups(owner, action, prefix, label):
    groups = []
    location = [action.fcurves.find(prefix + LOCATION, index=i) for i in range(3)]
    if any(location):
        groups.append(Group(label + "/location", location, list(owner.location), "location"))
    mode = owner.rotation_mode
    if mode == "QUATERNION":
        curves = [action.fcurves.find(prefix + "rotation_quaternion", index=i) for i in range(4)]
        if any(curves):
            groups.append(Group(label + "/rotation", curves, list(owner.rotation_quaternion),
                                "quaternion"))
    elif mode != "AXIS_ANGLE":
        curves = [action.fcurves.find(prefix + "rotation_euler", index=i) for i in range(3)]
        if any(curves):
            groups.append(Group(label + "/rotation", curves, list(owner.rotation_euler),
                                "euler", mode))
    return groups


def selected_groups(context):
    """The groups of the selected objects (object mode) and selected pose bones (pose mode),
    and the names of bodies skipped for their axis-angle rotation."""
    groups, skipped = [], []
    for ob in context.selected_objects:
        action = ob.animation_data.action if ob.animation_data else None
        if action is None:
            continue
        if ob.type == "ARMATURE" and ob.mode == "POSE":
            owners = [(pb, f'pose.bones["{pb.name}"].', f"{ob.name}:{pb.name}")
                      for pb in ob.pose.bones if pb.bone.select]
        else:
            owners = [(ob, "", ob.name)]
        for owner, prefix, label in owners:
            if owner.rotation_mode == "AXIS_ANGLE":
                skipped.append(label)
            groups.extend(_owner_groups(owner, action, prefix, label))
    return groups, skipped


def keys(curve):
    """A curve's key frames, values and selection as arrays."""
    n = len(curve.keyframe_points)
    co = np.empty(2 * n)
    curve.keyframe_points.foreach_get("co", co)
    selected = np.empty(n, dtype=bool)
    curve.keyframe_points.foreach_get("select_control_point", selected)
    return co[0::2], co[1::2], selected


def selected_range(groups):
    """The first and last selected key frame of the groups' curves, or None."""
    frames = []
    for group in groups:
        for curve in filter(None, group.curves):
            key_frames, _, selected = keys(curve)
            frames.append(key_frames[selected])
    frames = np.concatenate(frames) if frames else np.zeros(0)
    return (float(frames.min()), float(frames.max())) if frames.size else None


def sample(group, first, last, keep_selected):
    """The group's frames in [first, last] and its (n, k) values there; sets group.frames and,
    if keep_selected, group.pinned. None when no curve has a key in the range."""
    per_curve = [keys(c) if c else None for c in group.curves]
    frames = [f[(f >= first) & (f <= last)] for f, _, _ in filter(None, per_curve)]
    frames = np.unique(np.concatenate(frames)) if frames else np.zeros(0)
    if frames.size == 0:
        return None
    values = np.empty((frames.size, len(group.curves)))
    pinned = np.zeros(frames.size, dtype=bool)
    for k, (curve, data) in enumerate(zip(group.curves, per_curve)):
        if data is None:
            values[:, k] = group.defaults[k]
            continue
        f, v, selected = data
        at = np.searchsorted(f, frames).clip(0, f.size - 1)
        has_key = f[at] == frames
        values[has_key, k] = v[at[has_key]]
        for i in np.flatnonzero(~has_key):  # frames other curves key: read the curve there
            values[i, k] = curve.evaluate(frames[i])
        pinned[has_key] |= selected[at[has_key]]
    group.frames = frames
    group.pinned = np.flatnonzero(pinned) if keep_selected else None
    return values


def to_track_columns(group, values):
    """(positions, orientations) for the track of `values` (one of them None)."""
    if group.kind == "location":
        return values, None
    if group.kind == "quaternion":
        return None, values
    return None, rotations.euler_to_quaternion(values, group.order)


def from_track_columns(group, values, position, orientation):
    """The smoothed curve values per frame, (n, k), from the track's columns."""
    if group.kind == "location":
        return position
    if group.kind == "quaternion":
        return orientation
    return rotations.quaternion_to_euler(orientation, group.order, values[0])


def write(group, smoothed):
    """Moves each key of the group's curves at one of its frames (pinned ones excepted) to the
    smoothed value, handles with it."""
    hold = np.zeros(group.frames.size, dtype=bool)
    if group.pinned is not None:
        hold[group.pinned] = True
    for k, curve in enumerate(group.curves):
        if curve is None:
            continue
        points = curve.keyframe_points
        n = len(points)
        co, left, right = (np.empty(2 * n) for _ in range(3))
        points.foreach_get("co", co)
        points.foreach_get("handle_left", left)
        points.foreach_get("handle_right", right)
        at = np.searchsorted(group.frames, co[0::2]).clip(0, group.frames.size - 1)
        move = (group.frames[at] == co[0::2]) & ~hold[at]
        delta = np.where(move, smoothed[at, k] - co[1::2], 0.0)
        for array in (co, left, right):
            array[1::2] += delta
        points.foreach_set("co", co)
        points.foreach_set("handle_left", left)
        points.foreach_set("handle_right", right)
        curve.update()
