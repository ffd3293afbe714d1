"""The lifting wing: 2D poses to 3D joints (`lifting.lift`) and the pure-numpy
retargeting math that turns 3D joints into bone rotations (`retarget`)."""
