"""POSEFAIR_OT_smooth: smooths the selected objects' and pose bones' location and rotation
F-curves in one posefair request, as named steps: gather the curves, connect, smooth, write.
"""
import traceback

import bpy

from . import fcurves

ADDON = __package__


def _posefair():
    import posefair  # the package vendored in the add-on (vendor/), or an installed one
    return posefair


def _seconds_per_frame(scene):
    return scene.render.fps_base / scene.render.fps


class _Progress:
    """The status bar's progress (a number per step) and text, where Blender has a window."""

    def __init__(self, context, steps):
        self.wm = context.window_manager
        self.workspace = getattr(context, "workspace", None)
        self.step = 0
        self.wm.progress_begin(0, steps)

    def next(self, text):
        self.step += 1
        self.wm.progress_update(self.step)
        if self.workspace is not None:
            self.workspace.status_text_set(f"posefair: {text}")

    def end(self):
        self.wm.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)


class POSEFAIR_OT_smooth(bpy.types.Operator):
    """Smooth the selected objects' and pose bones' location and rotation keys with posefair"""

    bl_idname = "posefair.smooth"
    bl_label = "Smooth with posefair"
    bl_options = {"REGISTER", "UNDO"}

    position_cutoff_hz: bpy.props.FloatProperty(
        name="Location cutoff (Hz)", min=0.0, default=0.0,
        description="Where the location smoother's gain is 1/2; 0 = automatic (chosen from the keys)")
    orientation_cutoff_hz: bpy.props.FloatProperty(
        name="Rotation cutoff (Hz)", min=0.0, default=0.0,
        description="Where the rotation smoother's gain is 1/2; 0 = automatic (chosen from the keys)")
    keep_selected_keys: bpy.props.BoolProperty(
        name="Keep selected keys", default=False,
        description="Hold the selected keys exactly (the curves pass through them)")
    frame_range: bpy.props.EnumProperty(
        name="Range", default="SCENE",
        items=[("SCENE", "Scene", "The scene's frame range"),
               ("SELECTED_KEYS", "Selected keys", "From the first to the last selected key")])
    server: bpy.props.StringProperty(
        name="Server", default="",
        description="HOST:PORT of a posefair server; empty: the add-on preferences' server, "
                    "or a local one started for this call")

    @classmethod
    def poll(cls, context):
        return bool(context.selected_objects)

    def execute(self, context):
        progress = _Progress(context, 4)
        try:
            return self._smooth(context, progress)
        except ImportError as e:  # the package's modules or Debian's grpc/protobuf missing
            self.report({"ERROR"}, f"posefair: cannot load the posefair package ({e}); "
                                   "install python3-grpcio, python3-protobuf and python3-numpy")
            return {"CANCELLED"}
        except Exception as e:  # noqa: B902 - a Blender report, not a traceback, for users
            traceback.print_exc()  # the details go to the console
            self.report({"ERROR"}, f"posefair: {type(e).__name__}: {e}")
            return {"CANCELLED"}
        finally:
            progress.end()

    def _smooth(self, context, progress):
        groups, values = self._gather(context)
        if not groups:
            return {"CANCELLED"}
        progress.next(f"smoothing {len(groups)} tracks")
        posefair = _posefair()
        try:
            with self._connect(context, posefair) as client:
                progress.next("waiting for the server")
                results = client.smooth_tracks(self._tracks(context, groups, values, posefair),
                                               **self._options())
        except posefair.Error as e:
            self.report({"ERROR"}, f"posefair: {e}")
            return {"CANCELLED"}
        progress.next("writing keys")
        for group, value in zip(groups, values):
            r = results[group.name]
            fcurves.write(group, fcurves.from_track_columns(group, value, r.position,
                                                            r.orientation))
        self.report({"INFO"}, f"posefair: smoothed {len(groups)} tracks")
        return {"FINISHED"}

    def _gather(self, context):
        """The groups with keys in the range, and their values; reports why when none."""
        groups, skipped = fcurves.selected_groups(context)
        for label in skipped:
            self.report({"WARNING"}, f"posefair: {label}: axis-angle rotations are left alone")
        if self.frame_range == "SELECTED_KEYS":
            span = fcurves.selected_range(groups)
            if span is None:
                self.report({"ERROR"}, "posefair: no selected keys to take the range from")
                return [], []
        else:
            span = (context.scene.frame_start, context.scene.frame_end)
        kept, values = [], []
        for group in groups:
            value = fcurves.sample(group, span[0], span[1], self.keep_selected_keys)
            if value is not None:
                kept.append(group)
                values.append(value)
        if not kept:
            self.report({"ERROR"}, "posefair: nothing to smooth: select objects or pose bones "
                                   "with location or rotation keys in the range")
        return kept, values

    def _tracks(self, context, groups, values, posefair):
        step = _seconds_per_frame(context.scene)
        tracks = {}
        for group, value in zip(groups, values):
            position, orientation = fcurves.to_track_columns(group, value)
            # Quaternion keys keep their own signs, so Blender interpolates them as before.
            options = {"output_sign": "MATCH_INPUT"} if group.kind == "quaternion" else None
            tracks[group.name] = posefair.Track(group.frames * step, position=position,
                                                orientation=orientation,
                                                pinned_frames=group.pinned, options=options)
        return tracks

    def _options(self):
        options = {}
        if self.position_cutoff_hz > 0:
            options["position_cutoff_hz"] = self.position_cutoff_hz
        if self.orientation_cutoff_hz > 0:
            options["orientation_cutoff_hz"] = self.orientation_cutoff_hz
        return options

    def _connect(self, context, posefair):
        prefs = context.preferences.addons[ADDON].preferences
        target = self.server or prefs.server
        if target:
            token_file = bpy.path.abspath(prefs.token_file) if prefs.token_file else None
            return posefair.connect(target, token_file=token_file)
        binary = bpy.path.abspath(prefs.server_binary) if prefs.server_binary else None
        return posefair.local(server_binary=binary)


class PosefairPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON

    server: bpy.props.StringProperty(
        name="Server", default="",
        description="HOST:PORT of the posefair server to use; empty: start a local one per call")
    token_file: bpy.props.StringProperty(
        name="Token file", subtype="FILE_PATH", default="",
        description="A file whose first line is the server's bearer token")
    server_binary: bpy.props.StringProperty(
        name="Local server", subtype="FILE_PATH", default="",
        description="The posefair-server to start when no server is set (default: on PATH)")

    def draw(self, context):
        for name in ("server", "token_file", "server_binary"):
            self.layout.prop(self, name)


def menu_entry(self, context):
    self.layout.separator()
    self.layout.operator(POSEFAIR_OT_smooth.bl_idname)


CLASSES = (POSEFAIR_OT_smooth, PosefairPreferences)
MENUS = ("GRAPH_MT_key", "VIEW3D_MT_object_animation", "VIEW3D_MT_pose")


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    for menu in MENUS:
        getattr(bpy.types, menu).append(menu_entry)


def unregister():
    for menu in MENUS:
        getattr(bpy.types, menu).remove(menu_entry)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
