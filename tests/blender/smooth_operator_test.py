"""The posefair add-on in a real, headless Blender (run by ctest through blender -b):

  blender -b --factory-startup --python-exit-code 1 --python smooth_operator_test.py -- \
      ADDON_ZIP SERVER_BINARY

Installs the add-on from the zip the build makes, builds a scene (an object with Euler keys, an
armature with a quaternion bone and an Euler bone, every frame keyed, seeded noise on the keys),
and runs bpy.ops.posefair.smooth on a posefair-server it starts (the farm's HOST:PORT case) and
on the add-on's own local server; checks key counts and frames, the error to the clean curves,
pinned keys, undo, and errors reported as Blender reports.
"""
import math
import subprocess
import sys
import traceback

import bpy
import numpy as np
from mathutils import Euler, Quaternion

ZIP, SERVER = sys.argv[sys.argv.index("--") + 1:][:2]
FRAMES = range(1, 241)  # 4 s at 60 frames/s
PINNED = (60, 121, 200)
failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def clean_location(f):
    t = f / 60.0
    return np.array([math.sin(1.3 * t), 0.5 * math.cos(0.9 * t), 0.2 * t])


def clean_euler(f):
    t = f / 60.0
    return np.array([0.6 * math.sin(0.8 * t), 0.3 * math.cos(1.1 * t), 0.5 * t])


def key_curve(action, path, index, values, group):
    curve = action.fcurves.new(path, index=index, action_group=group)
    curve.keyframe_points.add(len(values))
    co = np.empty(2 * len(values))
    co[0::2] = list(FRAMES)
    co[1::2] = values
    curve.keyframe_points.foreach_set("co", co)
    curve.keyframe_points.foreach_set("select_control_point",
                                      [f in PINNED for f in FRAMES])
    curve.update()


def noise(rng, sigma, shape):
    """Seeded tracking noise, none on the pinned frames: those are keys an animator set."""
    values = rng.normal(0, sigma, shape)
    values[np.isin(list(FRAMES), PINNED)] = 0.0
    return values


def build_scene(rng):
    """Returns {curve key: clean values}; keys are (object, data path, index)."""
    for ob in list(bpy.data.objects):  # the factory scene's cube, camera and light
        bpy.data.objects.remove(ob)
    scene = bpy.context.scene
    scene.render.fps, scene.frame_start, scene.frame_end = 60, FRAMES[0], FRAMES[-1]
    clean = {}
    body = bpy.data.objects.new("Body", None)
    scene.collection.objects.link(body)
    body.rotation_mode = "XYZ"
    body.animation_data_create().action = bpy.data.actions.new("BodyAction")
    rig_data = bpy.data.armatures.new("RigData")
    rig = bpy.data.objects.new("Rig", rig_data)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for name, head in (("Arm", (0, 0, 0)), ("Hand", (0, 0, 1))):
        bone = rig_data.edit_bones.new(name)
        bone.head, bone.tail = head, (head[0], head[1], head[2] + 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    rig.pose.bones["Arm"].rotation_mode = "QUATERNION"
    rig.pose.bones["Hand"].rotation_mode = "YXZ"
    rig.animation_data_create().action = bpy.data.actions.new("RigAction")

    location = np.array([clean_location(f) for f in FRAMES])
    euler = np.array([clean_euler(f) for f in FRAMES])
    quaternion = np.array([Euler(e, "XYZ").to_quaternion() for e in euler])
    owners = ((body, "", "XYZ"), (rig, 'pose.bones["Arm"].', "QUATERNION"),
              (rig, 'pose.bones["Hand"].', "YXZ"))
    for ob, prefix, mode in owners:
        action = ob.animation_data.action
        noisy_location = location + noise(rng, 0.01, location.shape)
        for i in range(3):
            key_curve(action, prefix + "location", i, noisy_location[:, i], "g")
            clean[(ob.name, prefix + "location", i)] = location[:, i]
        if mode == "QUATERNION":
            noisy = quaternion + noise(rng, 0.01, quaternion.shape)
            noisy /= np.linalg.norm(noisy, axis=1)[:, None]
            for i in range(4):
                key_curve(action, prefix + "rotation_quaternion", i, noisy[:, i], "g")
                clean[(ob.name, prefix + "rotation_quaternion", i)] = quaternion[:, i]
        else:
            clean_mode = np.array([Quaternion(q).to_euler(mode) for q in quaternion])
            noisy = clean_mode + noise(rng, 0.02, clean_mode.shape)
            for i in range(3):
                key_curve(action, prefix + "rotation_euler", i, noisy[:, i], "g")
                clean[(ob.name, prefix + "rotation_euler", i)] = clean_mode[:, i]
    return clean


def curve(key):
    ob, path, index = key
    return bpy.data.objects[ob].animation_data.action.fcurves.find(path, index=index)


def snapshot(keys):
    """Per curve: (frames, values) of its keys."""
    out = {}
    for key in keys:
        points = curve(key).keyframe_points
        co = np.empty(2 * len(points))
        points.foreach_get("co", co)
        out[key] = (co[0::2].copy(), co[1::2].copy())
    return out


def rotation_errors(keys, values, clean):
    """Per body: RMS angle (rad) of its rotation keys to the clean rotation."""
    errors = {}
    for owner in {(k[0], k[1].rsplit("rotation", 1)[0]) for k in keys if "rotation" in k[1]}:
        ob, prefix = owner
        quaternion = prefix + "rotation_quaternion"
        if (ob, quaternion, 0) in keys:
            got = np.stack([values[(ob, quaternion, i)][1] for i in range(4)], axis=1)
            ref = np.stack([clean[(ob, quaternion, i)] for i in range(4)], axis=1)
            got = got / np.linalg.norm(got, axis=1)[:, None]
            dots = np.abs(np.sum(got * ref, axis=1)).clip(0, 1)
        else:
            mode = bpy.data.objects[ob].path_resolve(prefix + "rotation_mode") if prefix else \
                bpy.data.objects[ob].rotation_mode
            got = [Euler(e, mode).to_quaternion() for e in np.stack(
                [values[(ob, prefix + "rotation_euler", i)][1] for i in range(3)], axis=1)]
            ref = [Euler(e, mode).to_quaternion() for e in np.stack(
                [clean[(ob, prefix + "rotation_euler", i)] for i in range(3)], axis=1)]
            dots = np.array([abs(a.dot(b)) for a, b in zip(got, ref)]).clip(0, 1)
        errors[owner] = float(np.sqrt(np.mean((2 * np.arccos(dots)) ** 2)))
    return errors


def location_errors(keys, values, clean):
    errors = {}
    for ob, prefix in {(k[0], k[1][:-len("location")]) for k in keys if k[1].endswith("location")}:
        got = np.stack([values[(ob, prefix + "location", i)][1] for i in range(3)], axis=1)
        ref = np.stack([clean[(ob, prefix + "location", i)] for i in range(3)], axis=1)
        errors[(ob, prefix)] = float(np.sqrt(np.mean(np.sum((got - ref) ** 2, axis=1))))
    return errors


def check_smoothing(label, keys, before, clean, run, undo):
    """Runs the operator; checks frames, pins and errors, and with `undo` undo and redo."""
    bpy.ops.ed.undo_push(message="noisy keys")
    run()
    after = snapshot(keys)
    for key in keys:
        check(np.array_equal(after[key][0], before[key][0]), f"{label} {key}: key frames kept")
        pinned = np.isin(before[key][0], PINNED)
        check(np.array_equal(after[key][1][pinned], before[key][1][pinned]),
              f"{label} {key}: pinned keys unchanged exactly")
        check(not np.array_equal(after[key][1], before[key][1]), f"{label} {key}: smoothed")
    for name, errors in (("location", location_errors), ("rotation", rotation_errors)):
        old, new = errors(keys, before, clean), errors(keys, after, clean)
        for owner in old:
            check(new[owner] <= old[owner] / 2,
                  f"{label} {owner} {name}: error {old[owner]:.5f} -> {new[owner]:.5f} (<= 1/2)")
    if not undo:
        return
    bpy.ops.ed.undo()
    undone = snapshot(keys)
    check(all(np.array_equal(undone[k][1], before[k][1]) for k in keys),
          f"{label}: undo restores the noisy keys")
    bpy.ops.ed.redo()  # only the operator's own undo step brings its result back
    redone = snapshot(keys)
    check(all(np.array_equal(redone[k][1], after[k][1]) for k in keys),
          f"{label}: redo brings the smoothed keys back (the operator made one undo step)")
    bpy.ops.ed.undo()


def start_server():
    process = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--grace_seconds", "1"],
                               stderr=subprocess.PIPE, text=True)
    for line in process.stderr:
        if "(port " in line:
            return process, int(line.split("(port ")[1].split(")")[0])
    raise RuntimeError("posefair-server did not start")


def main():
    # ctest points BLENDER_USER_SCRIPTS at a scratch folder: the install goes there.
    bpy.ops.preferences.addon_install(filepath=ZIP, overwrite=True)
    rng = np.random.default_rng(20261222)
    clean = build_scene(rng)
    bpy.ops.preferences.addon_enable(module="posefair_blender")
    bpy.context.preferences.addons["posefair_blender"].preferences.server_binary = SERVER
    check(hasattr(bpy.ops.posefair, "smooth"), "the operator is registered")
    keys = list(clean)
    body_keys = [k for k in keys if k[0] == "Body"]
    rig_keys = [k for k in keys if k[0] == "Rig"]
    server, port = start_server()
    try:
        # Object mode, the farm's case: selection set by the script, a named server.
        bpy.context.view_layer.objects.active = bpy.data.objects["Body"]
        bpy.data.objects["Body"].select_set(True)
        check_smoothing("object mode", body_keys, snapshot(body_keys), clean,
                        lambda: bpy.ops.posefair.smooth(position_cutoff_hz=4,
                                                        orientation_cutoff_hz=4,
                                                        keep_selected_keys=True,
                                                        server=f"127.0.0.1:{port}"),
                        undo=False)
        # Pose mode, both bones, automatic strength, the add-on's own local server.
        bpy.data.objects["Body"].select_set(False)
        rig = bpy.data.objects["Rig"]
        rig.select_set(True)
        bpy.context.view_layer.objects.active = rig
        bpy.ops.object.mode_set(mode="POSE")
        for bone in rig.data.bones:
            bone.select = True
        check_smoothing("pose mode", rig_keys, snapshot(rig_keys), clean,
                        # As from the UI: EXEC_DEFAULT with an undo step.
                        lambda: bpy.ops.posefair.smooth("EXEC_DEFAULT", True,
                                                        keep_selected_keys=True),
                        undo=True)
        # The selected keys' range: only keys from the first to the last selected one move.
        before = snapshot(rig_keys)
        bpy.ops.posefair.smooth(frame_range="SELECTED_KEYS", position_cutoff_hz=4,
                                orientation_cutoff_hz=4, server=f"127.0.0.1:{port}")
        after = snapshot(rig_keys)
        for key in rig_keys:
            frames = before[key][0]
            outside = (frames < min(PINNED)) | (frames > max(PINNED))
            check(np.array_equal(after[key][1][outside], before[key][1][outside]) and
                  not np.array_equal(after[key][1][~outside], before[key][1][~outside]),
                  f"selected keys' range {key}: keys outside it unchanged, inside smoothed")
        # A server that is not there: a Blender error report, the keys untouched.
        before = snapshot(rig_keys)
        try:
            bpy.ops.posefair.smooth(server="127.0.0.1:1")
            check(False, "an unreachable server is reported")
        except RuntimeError as e:
            check("posefair: UNAVAILABLE" in str(e), f"an unreachable server is reported: {e}")
        after = snapshot(rig_keys)
        check(all(np.array_equal(after[k][1], before[k][1]) for k in rig_keys),
              "a failed call leaves the keys alone")
    finally:
        server.terminate()
        server.wait(10)
    if failures:
        print(f"{len(failures)} checks failed")
        sys.exit(1)
    print("all checks passed")


try:
    main()
except SystemExit:
    raise
except BaseException:
    traceback.print_exc()
    sys.exit(1)
