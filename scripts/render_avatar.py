"""Render the built-in avatar at a wide pose (arms raised and spread, legs apart, a knee
and the elbows bent, the torso turned) to a PNG, with the headless render's camera, floor,
sun and colours: the picture of the avatar in the README.

    .venv/bin/python scripts/render_avatar.py --out assets/docs/avatar.png [--resolution 400x400]
"""

import argparse
import math
import os
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import render_headless as rh  # noqa: E402

# bone: (world axis, degrees) turned about the bone's head, applied parent first
WIDE_POSE = (
    ("Spine", (0, 0, 1), 12), ("Chest", (0, 1, 0), -8), ("Head", (1, 0, 0), -12),
    ("UpperArm.L", (0, 1, 0), -115), ("ForeArm.L", (0, 1, 0), -40), ("Hand.L", (1, 0, 0), 30),
    ("UpperArm.R", (0, 1, 0), 80), ("UpperArm.R", (1, 0, 0), -40), ("ForeArm.R", (1, 0, 0), -70),
    ("Thigh.L", (0, 1, 0), -30), ("Shin.L", (0, 1, 0), 10),
    ("Thigh.R", (1, 0, 0), -55), ("Thigh.R", (0, 1, 0), 20), ("Shin.R", (1, 0, 0), 95),
    ("Foot.R", (1, 0, 0), -30),
)


def pose_wide(bpy, rig):
    from mathutils import Matrix

    for name, axis, degrees in WIDE_POSE:
        bone = rig.pose.bones[name]
        head = bone.matrix.translation.copy()
        turn = Matrix.Translation(head) @ Matrix.Rotation(math.radians(degrees), 4, axis) @ Matrix.Translation(-head)
        bone.matrix = turn @ bone.matrix
        bpy.context.view_layer.update()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--resolution", default="400x400")
    args = ap.parse_args()
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    out = os.path.abspath(args.out)
    tmp = tempfile.mkdtemp(prefix="m2d_avatar_")
    try:
        bpy = rh.start_blender(tmp)
        import _render_scene as rs

        scene = bpy.context.scene
        rs.set_resolution(scene, width, height, 24)
        scene.frame_start = scene.frame_end = 1
        assert "FINISHED" in bpy.ops.dance.add_avatar()
        rig = bpy.data.objects["Dancer"]
        pose_wide(bpy, rig)
        body = next(c for c in rig.children if c.type == "MESH")
        rs.paint_avatar(body)
        rs.set_engine(scene, "WORKBENCH")
        scene.display.render_aa = "8"  # one still frame: full anti-aliasing
        points = rs.body_points(scene, body, [1])
        rs.add_camera(scene, points, 1, margin=0.08)
        rs.add_floor(scene, points[0, :, :2].mean(axis=0), 8.0)
        rs.add_light(scene)
        rs.add_world(scene)
        rs.png_output(scene, out)
        scene.render.use_file_extension = False
        scene.render.image_settings.compression = 100  # a small file for the README
        bpy.ops.render.render(write_still=True, scene=scene.name)
        print(f"wrote {out}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
