"""Motion data for training: mocap importers (Acclaim ASF/AMC, BVH), mapping to
OpenPose BODY_25, virtual cameras, resampling, the original dataset's OpenPose layout,
gap filling, normalisation and the windowed training set. Pure numpy (scipy where
present); never torch, never bpy.

Conventions used throughout:
- 3D: right-handed, Z up, metres; a mocap subject's rest pose faces -Y (Blender's front
  view) with its left side towards +X.
- 2D: x to the viewer's right, y UP (image rows are flipped where files store pixels).
"""
