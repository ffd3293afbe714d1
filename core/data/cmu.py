"""The CMU motion-capture dance trials in ../shared/data/cmu: style label and capture
frame rate per trial (AMC files do not store the rate; see that folder's README.md)."""

import os
import re

from ..errors import DanceError

ATTRIBUTION = ("The data used in this project was obtained from mocap.cs.cmu.edu. "
               "The database was created with funding from NSF EIA-0196217.")

SUBJECT_FPS = {"05": 120.0, "60": 60.0, "61": 60.0, "143": 120.0, "18": 120.0, "55": 120.0, "90": 120.0}

STYLE_OF_TRIAL = {}
STYLE_OF_TRIAL.update({f"05_{k:02d}": "ballet" for k in range(1, 17)})
STYLE_OF_TRIAL.update({f"{s}_{k:02d}": "salsa" for s in ("60", "61") for k in range(1, 13)})
STYLE_OF_TRIAL.update({t: "pop" for t in ("143_35", "18_15", "55_12", "55_25", "55_27", "90_30", "90_31")})

TRIAL_NAME = re.compile(r"^(\d+)_(\d+)$")


def trial_fps(trial):
    subject = trial.split("_", 1)[0]
    if subject not in SUBJECT_FPS:
        raise DanceError(f"CMU trial {trial}: no known frame rate for subject {subject} "
                         f"(known: {', '.join(sorted(SUBJECT_FPS))}); add it to core/data/cmu.py")
    return SUBJECT_FPS[subject]


def split_group(trial):
    """Trials that must fall on the same side of a train/val split: subjects 60 and 61
    are one salsa couple captured together, so 60_k and 61_k are one group."""
    subject, number = trial.split("_", 1)
    if subject in ("60", "61"):
        return f"60+61_{number}"
    return trial


def find_trials(folder):
    """[(trial, style, fps, asf_path, amc_path)] for the known dance trials in `folder`,
    and the list of .amc trials that are not in the table (ignored, reported)."""
    folder = os.fspath(folder)
    found, unknown = [], []
    for name in sorted(os.listdir(folder)):
        stem, ext = os.path.splitext(name)
        if ext.lower() != ".amc" or not TRIAL_NAME.match(stem):
            continue
        if stem not in STYLE_OF_TRIAL:
            unknown.append(stem)
            continue
        asf = os.path.join(folder, stem.split("_", 1)[0] + ".asf")
        if not os.path.isfile(asf):
            raise DanceError(f"{os.path.join(folder, name)} needs its subject's skeleton {asf}, which is missing")
        found.append((stem, STYLE_OF_TRIAL[stem], trial_fps(stem), asf, os.path.join(folder, name)))
    return found, unknown
