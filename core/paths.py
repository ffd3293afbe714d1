"""Where shipped files live inside the extension."""

import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(ROOT, "assets")
DEFAULT_GENERATOR = os.path.join(ASSETS, "weights", "generator.npz")
DEFAULT_CLASSIFIER = os.path.join(ASSETS, "weights", "classifier.npz")
DEFAULT_LIFTER = os.path.join(ASSETS, "weights", "lifter.npz")
