"""Child process of test_addon_install: install a built extension zip the way a user
does, in a Python that looks like stock Blender's, and make a dance with it.

    python tests/run_installed_addon.py ZIP SONG STYLE OUT_JSON

HOME must point at an empty folder (the user configuration Blender installs into).
torch, scipy and soundfile are made unimportable first: stock Blender ships only
numpy, so the installed add-on must work without them."""

import importlib.abc
import json
import os
import sys

_NOT_IN_BLENDER = ("torch", "scipy", "soundfile")


class _StockBlenderPython(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in _NOT_IN_BLENDER:
            raise ImportError(f"{name} is not available in a stock Blender")
        return None


def main(zip_path, song, style, out_path):
    sys.meta_path.insert(0, _StockBlenderPython())
    sys.path[:] = [p for p in sys.path if os.path.abspath(p) != os.path.dirname(os.path.abspath(__file__))]
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    installed = bpy.ops.extensions.package_install_files(
        filepath=zip_path, repo="user_default", enable_on_install=True)
    module = "bl_ext.user_default.music_to_dance"
    package = sys.modules[module]
    report = {
        "install": sorted(installed),
        "enabled": module in bpy.context.preferences.addons,
        "module_file": package.__file__,
        "user_extensions": bpy.utils.user_resource("EXTENSIONS", path="user_default"),
    }
    report["load_music"] = sorted(bpy.ops.dance.load_music(filepath=song))
    report["add_avatar"] = sorted(bpy.ops.dance.add_avatar())
    # no preferences set: the generator weights shipped inside the extension are used
    report["generate"] = sorted(bpy.ops.dance.generate(seed=4, style=style))
    scene, rig = bpy.context.scene, bpy.data.objects["Dancer"]
    action = rig.animation_data.action
    compat = sys.modules[module + ".dance_addon.compat"]
    curves = compat.action_fcurves(action, rig)
    report.update(
        action=action.name, frame_range=list(action.frame_range),
        scene_range=[scene.frame_start, scene.frame_end], fcurves=len(curves),
        keys=sorted({len(fc.keyframe_points) for fc in curves}),
        blocked_loaded=sorted(m for m in sys.modules if m.partition(".")[0] in _NOT_IN_BLENDER),
        project_modules=sorted({os.path.dirname(m.__file__) for name, m in sys.modules.items()
                                if name.startswith(module) and getattr(m, "__file__", None)}),
    )
    heads = []
    for frame in (scene.frame_start, scene.frame_start + 30):
        scene.frame_set(frame)
        heads.append(list(rig.pose.bones["ForeArm.L"].tail))
    report["forearm_tails"] = heads
    with open(out_path, "w", encoding="utf-8") as f:
        json.dump(report, f)


if __name__ == "__main__":
    main(*sys.argv[1:5])
