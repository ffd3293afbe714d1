"""Evaluation metrics for generated dances (see shared/reference/metrics.md).

Pure numpy (scipy where it is cheap and present) on 2D BODY_25 sequences (T, 25, 2) in
body units (x to the viewer's right, y up, unit = median torso length), and on lifted 3D
sequences (T, 25, 3), Z up, metres. Torch is imported only by the learned-feature parts
(`stgcn_features`, `learned`)."""
