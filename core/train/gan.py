"""`python -m core train gan`: the paper's adversarial training, made reproducible.

BCE adversarial loss + 100 x L1 to real clips of the same style, label smoothing
(real targets U[0.7, 1.2], fake U[0, 0.3]), Adam for G (2e-3, betas 0.5/0.999), one D
step per G step, class-balanced sampling, GP-noise limb augmentation.
Every random draw derives from (seed, epoch), so a run resumed from its per-epoch
checkpoint continues exactly as if it had never stopped. `torchrun` gives
DistributedDataParallel (gloo on CPU, nccl on CUDA).

The L1 term. The paper pairs each generated clip with a random real clip of its style
("paired"). Its minimiser ignores the noise: the per-style median clip, and with weight
100 the generator collapses onto it (measured on CMU: generated pose spread across
seeds 0.0005 vs 0.4 real, by epoch 5). "nearest" (default) instead draws K noise
candidates per real clip, generates them without gradients and trains only the one
closest to that real clip (implicit maximum-likelihood estimation), so outputs are
pushed to cover the real clips rather than their mean. K = 1 falls back to the
nearest generated clip within the batch.

The discriminator. The paper's SGD at 2e-4 barely learns against an L1-driven G (its
loss stayed at 1.36-1.5, chance is 1.39, over 36 epochs), so the adversarial term did
nothing; Adam 2e-4 is the default, `--d-optimizer sgd` the paper's.

The style term (`--style-weight W`, not in the paper). A classifier of real motion
(core.train.style_judge, trained on the training split when the run starts, saved in every
checkpoint) labels each generated clip; W x its cross-entropy against the clip's style is
added to the generator loss, because the conditional discriminator alone let one style's
dances look like another's. `--judge-filter binomial` low-passes the judge's input properly
before it drops every 2nd frame; the default box4 leaks 8-10 Hz, and the frozen-judge model
learned to please its judge partly with jitter there. `--judge-mode adversarial` keeps
training the judge during the run, with a class "generated" for the generator's clips (one
judge step per G step, after D's), so the generator is pushed towards clips that look like
real motion of their style to a network that keeps learning what generated clips look like
(the shipped model's recipe; the judge is frozen by default).

The jerk term (`--jerk-weight W`, not in the paper): W x |log| of each generated clip's jerk
power over its matched real clip's. The raw generator output had 12-30 times the jerk power
of the real clips it was matched to (mean log excess 2.5 without, 3.4 with the style term;
two random real clips of a style: 0.7).

The spectrum term (`--spectrum-weight W`, not in the paper): W x the symmetric KL divergence
between the share of velocity power per frequency band of the generated clips of a style
(pooled over the batch) and that of all training windows of the style. Shares, not
powers, so it corrects where the motion's energy sits (the raw generator put about half of
it above 8 Hz, real dances 0.5-4.4 %) without rewarding stillness, which the jerk term did.
Measured in the model card: weight 0.25 brings jerk and foot skating to the real level but
loses pop's recognition at the CPU budget, so it is off by default.

The novelty term (`--novelty-weight W`, not in the paper): the matched L1 pulls every
generated clip towards a training clip, and pop, with five training trials, came out
closer to them than unseen real pop is (the copy check failed at its 5th percentile). W x
the mean shortfall of each clip's distance to its nearest training window of its style
(the copy check's distance on poses, each frame about its own mid-hip) below a margin: how
far one training trial's windows are from the other trials' (`--novelty-quantile`, the
median by default). Training data only: the held-out trials never set the margin. A
smaller or differently built body is new to it as well as a new dance, so `--body-weight`
holds the bone lengths to the real ones. Measured on the pop tune (model card, Training):
with both, pop passes the copy check, but its kinetic FID and linear recognition get worse.

The orientation term (`--orientation-weight W`, not in the paper): pushed off its training
windows by the novelty term, pop's limbs came to point as ballet's do (the independent
linear classifier called 72-81 % of its windows ballet). W x the kinetic term's rank
matching on each clip's soft limb-orientation histograms (the independent check's own
features, core/metrics/independent.py) against the style's real training windows and their
mirror images: it holds how often each limb points which way, not which poses are danced.

The rigidity term (`--rigidity-weight W`, not in the paper): the body term holds each bone's
mean 2D length over a clip, not how much it stretches and shrinks within it. Measured on the
check's dances (no beat sync, no foot planting): each bone's length varies within a window 1.2-1.9 x
as much as in real motion of its style (mean coefficient of variation 0.31 / 0.21-0.27 / 0.28 against
real 0.17 / 0.14-0.18 / 0.20, ballet / pop / salsa), pop's hip width 3-5 x (0.23-0.31 against 0.04-0.07),
and pop's largest kinetic-FID gap is the right hip's horizontal energy (+2.2 to +3.8 held-out
standard deviations, the pelvis pumping about the left hip). W x the kinetic term's rank matching on
each clip's per-bone log coefficient of variation of length over the frames (BODY_BONES).

The excursion term (`--excursion-weight W`, not in the paper): the kinetic features see how fast
each joint moves from frame to frame, not how far a limb travels from a pose within seconds.
Measured on the check's songs: the shipped salsa holds its partner-frame arm, its elbows and
wrists moving 0.26 torso lengths about the mid-hip over 2 s against real salsa's 0.48-0.54.
W x the kinetic term's rank matching on each clip's log mean 2 s excursion of the elbows and wrists.

The anchor term (`--anchor-weight W` with `--tune-style`, not in the paper): a tune trains only
its style's rows, which on a parent whose shared weights suit the other styles left pop 4-7 x
the floor (model card). An anchored tune trains every weight on the tuned style's clips and
holds each other style's clips to the starting generator's from the same noise (W x mean L1),
as "learning without forgetting" does. Batch norm stays frozen as in a tune, so what trains is
what ships. `--anchor-legs-weight W` holds the tuned style's own lower body the same way, so a
term on its arms cannot buy them with faster legs; `--anchor-bones-weight W` holds its bones'
2D lengths, so that term cannot buy them with longer forearms either.

The feet term (`--feet-weight W`, not in the paper): before its tunes the generator's 2D ankles
sat too high over its feet (2D shins 0.72-0.81 x real in ballet and salsa; salsa's heel hung 2.0 x
and its big toe 2.2 x as far below the ankle as real), and lifted, its feet pointed 11-15 degrees
further down than real ones on every style (salsa's and ballet's tunes with it ship; pop's did not). W x the kinetic term's rank matching on each clip's log mean
2D lengths of the shins, the foot bones and the heel-to-toe spans (FEET_TERM_SPANS), and how
far each toe and heel hangs below its ankle (FEET_TERM_DROPS). With it,
the legs' and bones' anchors leave the ankles and feet to it, and `--anchor-feet-weight W` holds
the other styles' feet where the anchor's are and the tuned style's feet to the anchor's moves
(alone, the feet term made salsa's feet bob and moved pop's heels through the shared weights).
"""

import contextlib
import json
import math
import os
import shutil
import sys
import time

import numpy as np

from ..atomic import write_atomically
from ..data.dataset import SPLIT_RULES
from ..errors import DanceError
from ..metrics.independent import ANGLE_BINS, LIMB_BONES, mirror_windows
from ..motion.latent import sample_gp_noise
from ..skeleton import JOINT_INDEX, LIMBS, MID_HIP, PARENTS
from .merge import style_axis  # the rows a tune trains are the rows a merge of tunes takes
from .style_judge import JUDGE_FILTERS, JUDGE_MODES

L1_WEIGHT = 100.0
GENERATOR_LEARNING_RATE = 2e-3  # Adam on the generator (the paper's rate; every shipped network was trained at it)
TUNE_LEARNING_RATE = GENERATOR_LEARNING_RATE  # Adam on the tuned style's rows
CANDIDATES = 8  # noise samples searched per real clip by the "nearest" L1 term
# what runs saved before a setting existed were trained with, so --resume still matches them;
# also the trainer's defaults for these settings
SETTINGS_BEFORE_THEY_EXISTED = {"style_weight": 0.0, "judge_filter": "box4", "judge_mode": "frozen",
                                "jerk_weight": 0.0, "spectrum_weight": 0.0, "output_filter_share": 0.0,
                                "motion_weight": 0.0, "context_steps": 0, "split": "random",
                                "spread_weight": 0.0, "kinetic_weight": 0.0, "contact_weight": 0.0, "tune_style": None,
                                "style_norms": False, "novelty_weight": 0.0, "novelty_quantile": 0.5, "body_weight": 0.0,
                                "part_mix": 0.0, "part_mix_styles": None, "centre_limbs": False,
                                "tune_learning_rate": TUNE_LEARNING_RATE, "orientation_weight": 0.0,
                                "discriminator_only_until": 0, "rigidity_weight": 0.0,
                                "excursion_weight": 0.0,
                                "learning_rate": GENERATOR_LEARNING_RATE, "anchor_weight": 0.0,
                                "anchor_from": None, "anchor_orientation_weight": 0.0,
                                "anchor_legs_weight": 0.0, "anchor_bones_weight": 0.0, "feet_weight": 0.0,
                                "anchor_feet_weight": 0.0}
SPECTRUM_BAND_EDGES_HZ = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)  # lower edges; the last band runs to Nyquist
SPECTRUM_FLOOR = 1e-3  # band shares below this count as this: real bands above 5 Hz hold ~0.002-0.04
CHECKPOINT = "checkpoint.pt"
LOG = "log.jsonl"
LIMB_NOISE_STD = 2.6 / 35.0  # ~1/35 of the pose size (box diagonal ~2.6 torso lengths)
# Front-biased cameras. Side and back views (yaw 90, 180) make the same dance appear with
# either left-right order; the L1 term then averages them into poses with zero shoulder
# and hip width (measured: generated shoulder width 0.01 torso lengths, so the lifted
# avatar stood side-on). The lifter reads generated poses as seen from the front.
FRONT_YAWS = (0, 20, -20, 40, -40)


def add_train_parser(sub):
    p = sub.add_parser("gan", help="train the motion generator/discriminator")
    p.add_argument("--data", required=True, help="motion data folder (CMU asf/amc, BVH tree, or the paper's dataset)")
    p.add_argument("--styles", nargs="+", default=None, help="styles to train (default: all found)")
    p.add_argument("--out", required=True, help="run folder: checkpoint.pt, log.jsonl, config.json")
    p.add_argument("--epochs", type=int, default=500)
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--windows-per-epoch", type=int, default=2000, help="class-balanced draws per epoch")
    p.add_argument("--width", type=float, default=1.0, help="channel width multiplier (1.0 = paper size)")
    p.add_argument("--normalisation", choices=["root_window", "bbox"], default="root_window")
    p.add_argument("--fps", type=float, default=24.0)
    p.add_argument("--stride", type=int, default=16, help="window stride in frames (temporal-shift augmentation)")
    p.add_argument("--split", choices=SPLIT_RULES, default="matched",
                   help="which whole trials are held out for validation, ~15 %% per style: 'matched' (the set "
                        "whose motion is most like the rest's, by joint speed; the default) or 'random' (seeded; "
                        "what runs before the matched rule used)")
    p.add_argument("--reconstruction", choices=["nearest", "paired"], default="nearest",
                   help="L1 term: to the nearest generated clip per real clip (default), or the paper's random pairing")
    p.add_argument("--l1-weight", type=float, default=L1_WEIGHT)
    p.add_argument("--candidates", type=int, default=CANDIDATES,
                   help="nearest L1: noise samples tried per real clip, the closest one is trained (1 = "
                        "nearest within the batch)")
    p.add_argument("--d-optimizer", choices=["adam", "sgd"], default="adam",
                   help="discriminator optimiser: Adam 2e-4 (default) or the paper's SGD 2e-4")
    p.add_argument("--yaws", default=",".join(str(y) for y in FRONT_YAWS),
                   help="virtual camera yaws in degrees from the dancer's facing, comma-separated (3D sources)")
    p.add_argument("--architecture", type=int, choices=[2, 3], default=2,
                   help="generator architecture: 2 (per-node biases, default) or 3 (also per-node up-sampling gains)")
    p.add_argument("--style-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: cross-entropy of a style classifier (trained "
                        "on the training split at the start of the run) on generated clips; 0 = off, the paper")
    p.add_argument("--judge-filter", choices=list(JUDGE_FILTERS), default="box4",
                   help="low-pass of the style judge's input before it takes every 2nd frame: box4 (4-frame means, "
                        "the default; leaks 8-10 Hz) or binomial (blocks it)")
    p.add_argument("--judge-mode", choices=list(JUDGE_MODES), default="frozen",
                   help="frozen: the style judge stays as trained on real motion; adversarial (the shipped model's recipe): "
                        "it gains a class 'generated' and keeps learning real clips' styles and to spot generated "
                        "ones during the run, so the generator cannot keep fooling one fixed network")
    p.add_argument("--jerk-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: |log| of each generated clip's jerk (third "
                        "difference) power over its matched real clip's; 0 = off")
    p.add_argument("--spectrum-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: symmetric KL divergence between the generated and "
                        "the training windows' shares of velocity power per frequency band, per style; 0 = off")
    p.add_argument("--output-filter", dest="output_filter_share", type=float, default=0.0, metavar="SHARE",
                   help="put a fixed per-style low-pass after the generator, in training and in the exported "
                        "model: cutoff where SHARE (e.g. 0.99) of the style's real joint-velocity power lies "
                        "(core/motion/output_filter.py); 0 = none (the runtime then smooths with a spline)")
    p.add_argument("--motion-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: mean |log| ratio of the generated clips' per-joint "
                        "speed and motion amplitude to the style's real ones (batch means per style); 0 = off")
    p.add_argument("--spread-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: how the generated clips' per-joint speeds spread "
                        "across clips against the style's real spread (sorted per-clip speeds against the real "
                        "quantiles at the same ranks, mean |log| ratio); 0 = off")
    p.add_argument("--kinetic-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the spread term's rank matching on the kinetic "
                        "features the check's kinetic FID uses (log horizontal and vertical kinetic energy and "
                        "mean acceleration per joint) and on the clip's bone lengths, against the style's real "
                        "quantiles; 0 = off")
    p.add_argument("--contact-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: how far the generated feet slide while on the floor, "
                        "the check's 2D foot skating made smooth (sigmoid contact weights), plus how far each "
                        "style's share of frames with a foot on the floor falls below half its real share; 0 = off")
    p.add_argument("--novelty-weight", type=float, default=0.0,
                   help="weight of an extra generator loss against copying: how far each generated clip falls "
                        "short of a margin in its distance to the nearest training window of its style (the copy "
                        "check's distance on the poses, every frame about its mid-hip), relative to the margin; 0 = off")
    p.add_argument("--body-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the kinetic term's rank matching on each clip's bone "
                        "lengths and hip and shoulder widths alone, against the style's real quantiles, to hold "
                        "the body while another term pulls at it; 0 = off")
    p.add_argument("--orientation-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the kinetic term's rank matching on each clip's soft "
                        "histograms of where its limbs point in the image (the independent check's limb-orientation "
                        "features), against the style's real quantiles, left-right mirrored copies included; 0 = off")
    p.add_argument("--rigidity-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the kinetic term's rank matching on how much each bone's "
                        "2D length varies within a clip (log coefficient of variation over the frames, the hip and "
                        "shoulder widths included), against the style's real quantiles; 0 = off")
    p.add_argument("--excursion-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the kinetic term's rank matching on how far each elbow "
                        "and wrist moves about the mid-hip between frames 2 s apart, against the style's real "
                        "quantiles (arms out of a held pose); 0 = off")
    p.add_argument("--feet-weight", type=float, default=0.0,
                   help="weight of an extra generator loss: the kinetic term's rank matching on each clip's 2D "
                        "lengths of the shins, the foot bones and the heel-to-toe spans and how far each toe and "
                        "heel hangs below its ankle, against the style's real quantiles (the ankle's height over "
                        "the foot sets the lifted foot's pitch); with it "
                        "--anchor-legs-weight and --anchor-bones-weight leave the ankles and feet to this term; "
                        "0 = off")
    p.add_argument("--novelty-quantile", type=float, default=0.5,
                   help="the novelty term's margin per style: this quantile of the training windows' distances "
                        "to the nearest window of another trial (how far one real performance is from the rest)")
    p.add_argument("--part-mix", type=float, default=0.0, metavar="SHARE",
                   help="show the discriminator and the L1 term this share of real windows as mixes: the upper "
                        "body of one window over the hips and legs of a window of another trial of the same style "
                        "(core/train/part_mix.py), new real-looking combinations for a style with few trials; 0 = off")
    p.add_argument("--part-mix-styles", nargs="+", default=None, metavar="STYLE",
                   help="the styles --part-mix mixes (default: every style with more than one trial)")
    p.add_argument("--context-steps", type=int, default=0,
                   help="generate this many extra latent steps (16 frames each) before and after every training "
                        "clip and score only the middle 64 frames, so training sees motion away from the clip's "
                        "edges, as a song's is (edge frames of a 64-frame clip moved 2-3.5x faster than its "
                        "middle); 0 = none")
    p.add_argument("--tune-style", default=None, metavar="STYLE",
                   help="with --init-from: learn only this style's embedding (with --style-norms also its gains "
                        "and biases) on the checkpoint's generator; every "
                        "other weight of the generator stays as it is (batch norm on its running statistics, "
                        "dropout off, as at inference), so the other styles' dances do not change at all, while "
                        "the discriminator and the style judge go on learning every style")
    p.add_argument("--anchor-weight", type=float, default=0.0,
                   help="with --tune-style: train every weight of the generator, not only the style's rows "
                        "(the shared ones at --learning-rate, e.g. 2e-4; batch norm and dropout still as at "
                        "inference), and hold the other styles to the starting "
                        "generator's dances: W x the mean L1 between each other-style clip and the starting "
                        "generator's clip from the same noise; only the tuned style's clips get the adversarial, "
                        "L1 and extra terms. The result is a whole network, not a tune to merge; 0 = off")
    p.add_argument("--anchor-orientation-weight", type=float, default=0.0,
                   help="with --anchor-weight: also hold each other-style clip's limb-orientation histograms (the "
                        "independent check's features) to the anchor generator's clip's: W x their mean L1. The L1 "
                        "on the joints lets a few windows change what the check's linear classifier calls them; "
                        "0 = off")
    p.add_argument("--anchor-legs-weight", type=float, default=0.0,
                   help="with --anchor-weight: also hold the tuned style's lower body (mid-hip, hips, knees, "
                        "ankles, heels, toes) to the anchor generator's clip from the same noise: W x their mean L1, "
                        "so the other terms change its upper body only (the excursion term alone sped salsa's "
                        "legs up with its arms); 0 = off")
    p.add_argument("--anchor-bones-weight", type=float, default=0.0,
                   help="with --anchor-weight: also hold the length of each of the tuned style's 2D bones (its log "
                        "mean over the clip) to the anchor generator's clip's from the same noise: W x their mean L1, "
                        "so a term on where the arms go is not met by longer or shorter ones (the excursion term "
                        "alone gave salsa 2D forearms 1.34-1.44 x real); unlike --body-weight it asks for no "
                        "length the anchor does not already have; 0 = off")
    p.add_argument("--anchor-feet-weight", type=float, default=0.0,
                   help="with --anchor-weight: also hold every clip's ankles and feet to the anchor generator's clip "
                        "from the same noise, the other styles' where they are and the tuned style's as they move "
                        "from frame to frame: W x their mean L1, so --feet-weight reshapes the tuned style's feet "
                        "without making them bob, or moving the other styles' feet; 0 = off")
    p.add_argument("--anchor-from", default=None, metavar="PATH",
                   help="with --anchor-weight and --init-from: hold the other styles to this generator's dances "
                        "(a checkpoint RUN/epochs/epN.pt, a run folder or an exported .npz of the same network) instead of the "
                        "starting generator's, e.g. the parent a chain of anchored runs began from, so that the "
                        "other styles do not drift from run to run; a resumed run keeps its anchor")
    p.add_argument("--style-norms", action="store_true",
                   help="give the generator a gain and a bias per style and channel after every batch norm "
                        "(conditional batch norm; identity at the start, so a checkpoint without them seeds one "
                        "with them unchanged); with --tune-style they are tuned with the style's embedding")
    p.add_argument("--centre-limbs", action="store_true",
                   help="put the neck and mid-hip on the midpoints of the shoulders and hips after the generator, "
                        "in training as the runtime always does (core/motion/midpoints.py: each pair of limbs moves "
                        "rigidly), so every loss scores the skeleton that ships")
    p.add_argument("--learning-rate", type=float, default=GENERATOR_LEARNING_RATE,
                   help=f"Adam's learning rate for the whole generator (default {GENERATOR_LEARNING_RATE:g}, the "
                        "paper's), e.g. lower to go on training a trained network (--init-from) in smaller steps; "
                        "--tune-style uses --tune-learning-rate instead")
    p.add_argument("--tune-learning-rate", type=float, default=TUNE_LEARNING_RATE,
                   help=f"Adam's learning rate for --tune-style (default {TUNE_LEARNING_RATE:g}, the generator's own)")
    p.add_argument("--init-from", default=None, metavar="CHECKPOINT",
                   help="start a new run from this checkpoint's networks (and its optimisers, except the "
                        "generator's when --tune-style is given); the run's settings are the command's. An "
                        "exported generator (.npz, e.g. assets/weights/generator.npz) seeds the generator alone: "
                        "the discriminator starts untrained (see --discriminator-only-until)")
    p.add_argument("--discriminator-only-until", type=int, default=0, metavar="EPOCH",
                   help="train only the discriminator (and an adversarial style judge) until the run has this "
                        "many epochs (checkpoints up to epEPOCH.pt hold the generator unchanged), then both: lets an "
                        "untrained discriminator catch up with a trained generator (--init-from an .npz, whose "
                        "epoch count the run goes on from); 0 = off")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-minutes", type=float, default=None, help="stop after the epoch that passes this wall time")
    p.add_argument("--cache", default=None, help="folder for the prepared-windows cache (default RUN/cache)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--keep-every", type=int, default=0,
                   help="also keep every Nth epoch's checkpoint as RUN/epochs/epN.pt, for choosing the epoch to "
                        "ship on validation data (scripts/select_checkpoint.py); 0 keeps only the latest")
    p.add_argument("--resume", action="store_true", help="continue from RUN/checkpoint.pt")
    p.set_defaults(run=run)


class Progress:
    """A one-line progress bar on stderr: epoch, step, losses, elapsed, estimate."""

    def __init__(self, total_steps, enabled=True, budget_seconds=None, stream=None, first_step=0):
        self.total = total_steps
        self.first = first_step  # a resumed run: the steps before it took none of this run's time
        self.budget = budget_seconds  # --max-minutes: the run ends by then, whatever the epoch count
        self.start = time.time()
        self.enabled = enabled
        self.stream = stream or sys.stderr
        # a terminal gets one line redrawn twice a second; a log file a new line a minute
        self.interactive = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = 0.5 if self.interactive else 60.0
        self._last = 0.0

    def update(self, epoch, step, losses, final=False):
        now = time.time()
        if not self.enabled or (not final and now - self._last < self.every):
            return
        self._last = now
        frac = step / max(1, self.total)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        elapsed = now - self.start
        done = step - self.first
        eta = elapsed * (self.total - step) / done if done > 0 else float("nan")
        if self.budget is not None:
            eta = min(eta, max(0.0, self.budget - elapsed))
        text = " ".join(f"{k} {v:.3f}" for k, v in losses.items())
        line = f"epoch {epoch} [{bar}] {step}/{self.total} {text} {elapsed:.0f}s eta {eta:.0f}s"
        if self.interactive:
            self.stream.write(f"\r{line} " + ("\n" if final else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def jerk_power(clips):
    """(B, T, 25, 2) -> (B,): mean squared third difference over frames and joints."""
    return (clips.diff(n=3, dim=1) ** 2).sum(dim=-1).mean(dim=(1, 2))


def jerk_mismatch(torch, fake, real):
    """The jerk term (--jerk-weight): mean over clips of |log| of fake[i]'s jerk power over
    real[i]'s (its matched real clip, same style). Two-sided, because a one-sided penalty
    (jerk above the real clip's only) froze the dances: real clips range from still to
    sharp, the generator cannot tell which one it is matched to, so it went under all of
    them (weight 3, epoch 10: speed a quarter of real, jerk a fifth). The minimiser of the
    two-sided term is the median real jerk. In logs, because a fresh generator's jerk is
    ~10^4 times the real one's and a plain ratio swamped every other loss. A tenth of the
    real batch's mean power is added to both, so nearly still real clips do not make the
    ratio explode."""
    real_power = jerk_power(real).detach()
    floor = 0.1 * real_power.mean()
    return torch.log((jerk_power(fake) + floor) / (real_power + floor)).abs().mean()


def band_matrix(torch, frames, fps, device=None):
    """(frequency bins of a `frames`-long velocity rfft, bands) 0/1 matrix of SPECTRUM_BAND_EDGES_HZ."""
    freqs = torch.fft.rfftfreq(frames, d=1.0 / fps)
    edges = torch.tensor(SPECTRUM_BAND_EDGES_HZ[1:], dtype=freqs.dtype)
    band = torch.bucketize(freqs, edges, right=True)
    return torch.nn.functional.one_hot(band, len(SPECTRUM_BAND_EDGES_HZ)).to(torch.float32).to(device)


def velocity_band_power(torch, clips, fps):
    """(B, T, 25, 2) -> (B, bands): Hann-windowed power of the joint velocities per band,
    summed over joints and axes. The mean velocity (steady travel) is removed first."""
    v = clips.diff(dim=1)
    v = v - v.mean(dim=1, keepdim=True)
    window = torch.hann_window(v.shape[1], periodic=False, dtype=v.dtype, device=v.device)
    power = (torch.fft.rfft(v * window[None, :, None, None], dim=1).abs() ** 2).sum(dim=(2, 3))
    return power @ band_matrix(torch, v.shape[1], fps, v.device)


def band_shares(power):
    return power / power.sum(dim=-1, keepdim=True).clamp_min(1e-12)


def style_spectra(torch, windows, styles, num_styles, fps, chunk=1024):
    """(num_styles, bands): each style's share of velocity power per band over all its windows."""
    total = torch.zeros(num_styles, len(SPECTRUM_BAND_EDGES_HZ), dtype=torch.float64)
    for start in range(0, len(windows), chunk):
        power = velocity_band_power(torch, torch.from_numpy(windows[start:start + chunk]), fps).double()
        total.index_add_(0, torch.from_numpy(styles[start:start + chunk]), power)
    return band_shares(total).float()


def spectrum_mismatch(torch, fake, styles, reference, fps):
    """The spectrum term (--spectrum-weight): for each style in the batch, the symmetric KL
    divergence sum_b (g_b - r_b) log(g_b / r_b) between the generated clips' pooled band
    shares g and the style's reference shares r; averaged over the styles present. (A mean
    |log g_b / r_b| over bands was tried first: it is cheap to pile the power into one wrong
    band, whose log ratio barely moves, and on a test set that is what training did.)"""
    power = velocity_band_power(torch, fake, fps)
    terms = []
    for s in torch.unique(styles):
        shares = band_shares(power[styles == s].sum(dim=0))
        ref = reference[s]
        log_ratio = torch.log((shares + SPECTRUM_FLOOR) / (ref + SPECTRUM_FLOOR))
        terms.append(((shares - ref) * log_ratio).sum())
    return torch.stack(terms).mean()


def motion_statistics(torch, clips):
    """(B, T, 25, 2) -> (speed, amplitude), each (B, 25): a joint's mean speed per frame
    and its spread over the clip, sqrt(var x + var y). (Square roots with a floor: exact
    zeros have no gradient.)"""
    speed = ((clips.diff(dim=1) ** 2).sum(dim=-1) + 1e-12).sqrt().mean(dim=1)
    amplitude = (clips.var(dim=1, unbiased=False).sum(dim=-1) + 1e-12).sqrt()
    return speed, amplitude


def style_motion_reference(torch, windows, styles, num_styles, chunk=1024):
    """Per style (num_styles, 25) mean joint speed and amplitude of the real windows."""
    sums = torch.zeros(2, num_styles, windows.shape[2], dtype=torch.float64)
    counts = np.bincount(styles, minlength=num_styles).astype(np.float64)
    for start in range(0, len(windows), chunk):
        speed, amplitude = motion_statistics(torch, torch.from_numpy(windows[start:start + chunk]))
        ids = torch.from_numpy(styles[start:start + chunk])
        sums[0].index_add_(0, ids, speed.double())
        sums[1].index_add_(0, ids, amplitude.double())
    means = sums / torch.from_numpy(np.maximum(counts, 1.0))[None, :, None]
    return means[0].float(), means[1].float()


def motion_mismatch(torch, fake, styles, reference):
    """The motion term (--motion-weight): for each style in the batch, the mean over joints
    of |log| of the generated clips' mean speed over the style's real one, and the same for
    the amplitude; averaged over the two and over the styles present. Batch means, not
    per clip: real clips of a style range from nearly still to fast, and asking every clip
    for the mean would erase that range."""
    speed_ref, amplitude_ref = reference
    speed, amplitude = motion_statistics(torch, fake)
    terms = []
    for s in torch.unique(styles):
        mine = styles == s
        terms.append(0.5 * (torch.log(speed[mine].mean(dim=0) / speed_ref[s]).abs().mean()
                            + torch.log(amplitude[mine].mean(dim=0) / amplitude_ref[s]).abs().mean()))
    return torch.stack(terms).mean()


SPREAD_QUANTILES = 101  # quantiles of the real per-clip speeds kept per style and joint


def style_speed_quantiles(torch, windows, styles, num_styles, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, 25): per style, quantiles 0..1 of the real clips' mean
    speed per joint (motion_statistics); a style without windows gets ones."""
    speeds = _per_clip(torch, windows, lambda clips: motion_statistics(torch, clips)[0].double(), chunk)
    return _style_quantiles(torch, speeds, styles, num_styles, fill=1.0)


def _per_clip(torch, windows, features, chunk):
    """`features(clips)` of (N, T, 25, 2) numpy windows, `chunk` windows at a time: (N, F)."""
    return torch.cat([features(torch.from_numpy(windows[start:start + chunk]))
                      for start in range(0, len(windows), chunk)])


def _style_quantiles(torch, features, styles, num_styles, fill):
    """(N, F) per-clip features -> (num_styles, SPREAD_QUANTILES, F) float32: per style, the
    quantiles 0..1 of its clips' features; a style without clips gets `fill`."""
    ids = torch.from_numpy(np.asarray(styles))
    levels = torch.linspace(0.0, 1.0, SPREAD_QUANTILES, dtype=torch.float64)
    out = torch.full((num_styles, SPREAD_QUANTILES, features.shape[1]), fill, dtype=torch.float64)
    for s in range(num_styles):
        mine = features[ids == s]
        if len(mine):
            out[s] = torch.quantile(mine, levels, dim=0)
    return out.float()


def _rank_mismatch(torch, values, styles, quantiles, gap):
    """For each style with at least two clips: its clips' (n, F) values sorted per feature,
    against the style's quantiles at the same ranks, `gap(ordered, target)` averaged; the
    mean over those styles (0 with a gradient path when there are none)."""
    terms = []
    for s in torch.unique(styles):
        mine = values[styles == s]
        if len(mine) < 2:
            continue
        ordered = torch.sort(mine, dim=0).values
        terms.append(gap(ordered, _targets_at_ranks(torch, quantiles[s], len(mine))).mean())
    if not terms:
        return values.sum() * 0.0
    return torch.stack(terms).mean()


def _targets_at_ranks(torch, table, n):
    """(Q, F) quantile table -> (n, F): the values at ranks (k + 0.5) / n, linear between
    stored quantiles."""
    grid = table.shape[0] - 1
    position = (torch.arange(n, dtype=torch.float32, device=table.device) + 0.5) / n * grid
    low = position.floor().long().clamp(max=grid - 1)
    frac = (position - low.float())[:, None]
    return (1.0 - frac) * table[low] + frac * table[low + 1]


def speed_spread_mismatch(torch, fake, styles, quantiles):
    """The spread term (--spread-weight): for each style with at least two clips in the batch,
    the clips' mean speed per joint, sorted, against the real quantiles at the same ranks
    ((k + 0.5) / n, linear between stored quantiles): mean |log| ratio, averaged over the
    styles present. The motion term matches the batch mean only: real pop stands still in
    most clips and moves a lot in a few, and a dance that moves moderately in every clip has
    the same mean (measured: generated pop's median ankle kinetic energy 8 x the real one's)."""
    speed, _ = motion_statistics(torch, fake)
    return _rank_mismatch(torch, speed, styles, quantiles,
                          lambda ordered, target: torch.log(ordered / target.clamp(min=1e-6)).abs())


KINETIC_FLOOR = 1e-4  # added to the kinetic features before their log: still joints have ~0 energy


def kinetic_statistics(torch, clips, fps):
    """(B, T, 25, 2) -> (B, 75) log kinetic features, as the check's kinetic FID computes them
    (core/metrics/kinetic.py): per joint the mean horizontal and vertical kinetic energy and
    the mean acceleration magnitude, in body units per second."""
    vel = clips.diff(dim=1) * fps
    acc = clips.diff(n=2, dim=1) * (fps * fps)
    features = torch.cat([0.5 * (vel[..., 0] ** 2).mean(dim=1), 0.5 * (vel[..., 1] ** 2).mean(dim=1),
                          ((acc ** 2).sum(dim=-1) + 1e-12).sqrt().mean(dim=1)], dim=1)
    return torch.log(features + KINETIC_FLOOR)


BONES = tuple((j, parent) for j, parent in enumerate(PARENTS) if parent >= 0)
# The body term's bones: the skeleton's, and the hip and shoulder widths. With the tree's bones
# alone the novelty term folded pop's pelvis (mid-hip off the line of the hips, hip width 0.45 x
# real at full hip-bone length), where in real data the two hips and the mid-hip are in line.
BODY_BONES = BONES + ((12, 9), (5, 2))
# The body term also holds each foot's heel-to-big-toe span: the tree's foot bones both hang from
# the ankle, and the shipped salsa kept their lengths while its heel swung round under the toe
# (2D heel to toe 0.09 torso lengths in the check's frontal view, its training trials 0.18 there), so
# its lifted heels rode up.
FOOT_SPANS = ((JOINT_INDEX["LHeel"], JOINT_INDEX["LBigToe"]), (JOINT_INDEX["RHeel"], JOINT_INDEX["RBigToe"]))
BODY_TERM_SPANS = BODY_BONES + FOOT_SPANS


def _log_gap(ordered, target):
    """The rank matching's gap for features that are logs already: their absolute difference."""
    return (ordered - target).abs()


def bone_lengths(torch, clips, bones=BONES):
    """(B, T, 25, 2) -> (B, T, len(bones)): each bone's 2D length in every frame."""
    ends = torch.tensor([j for j, _ in bones], device=clips.device)
    starts = torch.tensor([p for _, p in bones], device=clips.device)
    return ((clips[:, :, ends] - clips[:, :, starts]) ** 2).sum(dim=-1).add(1e-12).sqrt()


def bone_statistics(torch, clips, bones=BONES):
    """(B, T, 25, 2) -> (B, len(bones)): each bone's log mean 2D length over the clip."""
    return torch.log(bone_lengths(torch, clips, bones).mean(dim=1) + KINETIC_FLOOR)


def body_statistics(torch, clips, fps):
    """(B, T, 25, 2) -> (B, 75 + 24): the log kinetic features and each bone's log mean 2D
    length over the clip. The lengths are there so the kinetic term cannot be met by a
    smaller body or one turned side-on (measured without them: pop's shoulders came out at
    0.45 x the real width, its torso at 0.6 x)."""
    return torch.cat([kinetic_statistics(torch, clips, fps), bone_statistics(torch, clips)], dim=1)


def body_term_spans(config):
    """The spans the body term holds: BODY_TERM_SPANS, less those whose two ends
    --anchor-legs-weight holds to the anchor's already. With both on the same joints the two
    terms pulled the tuned style's legs apart and the shared weights moved the other styles:
    in an anchored salsa tune pop's planted-foot frames in the check fell 588 -> 93 in three
    epochs with the heel-to-toe spans held, and pop's kinetic FID rose 1.41 -> 1.53-1.63 with
    the leg bones held (1.41 with neither)."""
    if config.get("anchor_legs_weight", 0.0) <= 0:
        return BODY_TERM_SPANS
    held = set(anchored_leg_joints(config))
    return tuple(span for span in BODY_TERM_SPANS if not set(span) <= held)


def style_bone_quantiles(torch, windows, styles, num_styles, chunk=1024, spans=BODY_TERM_SPANS):
    """(num_styles, SPREAD_QUANTILES, len(spans)): per style, quantiles 0..1 of the real
    clips' bone_statistics over `spans`; a style without windows gets zeros."""
    features = _per_clip(torch, windows, lambda clips: bone_statistics(torch, clips.double(), spans), chunk)
    return _style_quantiles(torch, features, styles, num_styles, fill=0.0)


def body_mismatch(torch, fake, styles, quantiles, spans=BODY_TERM_SPANS):
    """The body term (--body-weight): the kinetic term's rank matching on the lengths of
    `spans` alone, so a term that rewards looking unlike the training clips
    (--novelty-weight) is not met with another body: measured with the novelty term and the kinetic term's bone
    lengths only, the torso came out 0.67 x real."""
    return _rank_mismatch(torch, bone_statistics(torch, fake, spans), styles, quantiles, _log_gap)


RIGIDITY_FLOOR = 1e-3  # added to the coefficient of variation before its log: real bones vary by 1-20 %


def bone_variation_statistics(torch, clips, bones=BODY_BONES):
    """(B, T, 25, 2) -> (B, len(bones)): each bone's log coefficient of variation of its 2D
    length over the clip's frames (standard deviation over mean): how much it stretches and
    shrinks, whatever the body's size."""
    lengths = bone_lengths(torch, clips, bones)
    # the variance's square root with an epsilon: a bone of constant length (std 0) keeps a finite gradient
    variation = (lengths.var(dim=1) + 1e-12).sqrt() / lengths.mean(dim=1).clamp(min=1e-6)
    return torch.log(variation + RIGIDITY_FLOOR)


def style_rigidity_quantiles(torch, windows, styles, num_styles, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, len(BODY_BONES)): per style, quantiles 0..1 of the real
    clips' bone_variation_statistics; a style without windows gets the floor's log."""
    features = _per_clip(torch, windows, lambda clips: bone_variation_statistics(torch, clips.double()), chunk)
    return _style_quantiles(torch, features, styles, num_styles, fill=math.log(RIGIDITY_FLOOR))


def rigidity_mismatch(torch, fake, styles, quantiles):
    """The rigidity term (--rigidity-weight): the kinetic term's rank matching on
    bone_variation_statistics, so bones stretch and shrink within a clip as much as the
    style's real ones do (foreshortening as the dancer turns), not more."""
    return _rank_mismatch(torch, bone_variation_statistics(torch, fake), styles, quantiles, _log_gap)


def style_kinetic_quantiles(torch, windows, styles, num_styles, fps, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, 99): per style, quantiles 0..1 of the real clips'
    body_statistics; a style without windows gets zeros."""
    features = _per_clip(torch, windows, lambda clips: body_statistics(torch, clips.double(), fps), chunk)
    return _style_quantiles(torch, features, styles, num_styles, fill=0.0)


def kinetic_mismatch(torch, fake, styles, quantiles, fps):
    """The kinetic term (--kinetic-weight): the spread term's rank matching on the check's
    kinetic features (log energies and accelerations per joint) and the bone lengths
    (body_statistics) instead of joint speeds: for each style with at least two clips in
    the batch, the sorted per-clip features against the real quantiles at the same ranks,
    mean absolute difference of the logs."""
    return _rank_mismatch(torch, body_statistics(torch, fake, fps), styles, quantiles, _log_gap)


FEET = ((JOINT_INDEX["LHeel"], JOINT_INDEX["LBigToe"]), (JOINT_INDEX["RHeel"], JOINT_INDEX["RBigToe"]))
CONTACT_HEIGHT = 0.05  # torso lengths above the clip's ground line: the check's contact (core/metrics/feet.py)
CONTACT_SOFTNESS = 0.01  # torso lengths: the contact weight goes from 0.27 to 0.73 over +-0.01 of it
SKATE_SPEED_30FPS = 0.02  # torso lengths a frame at 30 fps: the check's skating speed


CONTACT_FLOOR = 0.5  # the contact term's floor: a style's share of contact frames, over the real share


def _foot_contacts(torch, clips):
    """[(weight (B, T), heel, toe)] per foot: how far each frame has the foot on the floor, its
    heel and big toe both within CONTACT_HEIGHT of the clip's ground line (the 5th percentile
    of its lowest foot point), as sigmoid weights."""
    low = clips[:, :, [j for foot in FEET for j in foot], 1].amin(dim=-1)  # (B, T) lowest foot point
    ground = torch.quantile(low, 0.05, dim=1, keepdim=True)  # (B, 1)
    out = []
    for heel, toe in FEET:
        height = torch.maximum(clips[:, :, heel, 1], clips[:, :, toe, 1]) - ground
        out.append((torch.sigmoid((CONTACT_HEIGHT - height) / CONTACT_SOFTNESS), heel, toe))
    return out


def foot_slide(torch, clips, fps):
    """How far feet on the floor slide, as the check's 2D foot skating counts it, made smooth:
    each foot's horizontal step over the check's skating speed, in multiples of that speed,
    weighted by its contact (_foot_contacts). Returns the weighted slide per contact frame pair."""
    limit = SKATE_SPEED_30FPS * 30.0 / fps
    slide, contact = 0.0, 0.0
    for weight, heel, toe in _foot_contacts(torch, clips):
        both = weight[:, 1:] * weight[:, :-1]
        x = 0.5 * (clips[:, :, heel, 0] + clips[:, :, toe, 0])
        slide = slide + (both * torch.relu(x.diff(dim=1).abs() / limit - 1.0)).sum()
        contact = contact + both.sum()
    return slide / (contact + 1.0)


def contact_share(torch, clips):
    """(B,): each clip's share of frames with a foot on the floor, both feet averaged."""
    return torch.stack([weight.mean(dim=1) for weight, _, _ in _foot_contacts(torch, clips)]).mean(dim=0)


def style_contact_shares(torch, windows, styles, num_styles, chunk=1024):
    """(num_styles,): the real clips' mean contact_share per style (0 for a style without windows)."""
    shares = _per_clip(torch, windows, lambda clips: contact_share(torch, clips.double())[:, None], chunk)[:, 0]
    styles = torch.as_tensor(styles)
    return torch.stack([shares[styles == s].mean() if (styles == s).any() else shares.new_zeros(())
                        for s in range(num_styles)]).float()


def contact_mismatch(torch, fake, styles, shares, fps):
    """The contact term (--contact-weight): the feet's slide (foot_slide) plus how far each
    style's share of contact frames in the batch falls below CONTACT_FLOOR of its real share,
    relative to that floor. The slide alone was met by never standing: a whole-network run with
    it kept every style's feet off the floor (0 contact frames in 8 x 20 s) from epoch 80."""
    share = contact_share(torch, fake)
    shortfall = []
    for s in torch.unique(styles):
        floor = CONTACT_FLOOR * shares[s]
        if floor > 0:
            shortfall.append(torch.relu(1.0 - share[styles == s].mean() / floor))
    return foot_slide(torch, fake, fps) + (torch.stack(shortfall).mean() if shortfall else 0.0)


ORIENTATION_BONES = (np.array([JOINT_INDEX[a] for a, _ in LIMB_BONES]), np.array([JOINT_INDEX[b] for _, b in LIMB_BONES]))


def orientation_histograms(torch, clips):
    """(B, T, 25, 2) -> (B, bones * ANGLE_BINS): the independent check's limb-orientation
    histograms (core/metrics/independent.py, the same bins and linear sharing between
    neighbouring bins) in torch, so a loss can move them: each bone's image-plane angle
    split between its two nearest bins, averaged over the frames."""
    start, end = ORIENTATION_BONES
    d = clips[:, :, end] - clips[:, :, start]  # (B, T, bones, 2)
    position = torch.remainder(torch.atan2(d[..., 1], d[..., 0]), 2 * math.pi) / (2 * math.pi) * ANGLE_BINS
    low = position.detach().floor()
    frac = position - low  # the gradient flows through the share, the bin index is fixed
    low = low.long() % ANGLE_BINS
    bins = torch.nn.functional.one_hot(low, ANGLE_BINS).to(clips.dtype)
    after = torch.nn.functional.one_hot((low + 1) % ANGLE_BINS, ANGLE_BINS).to(clips.dtype)
    hist = ((1.0 - frac)[..., None] * bins + frac[..., None] * after).mean(dim=1)  # (B, bones, bins)
    return hist.reshape(clips.shape[0], -1)


def style_orientation_quantiles(torch, windows, styles, num_styles, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, bones * ANGLE_BINS): per style, quantiles 0..1 of the
    real clips' orientation_histograms, their left-right mirrored copies pooled in (as the
    independent classifier is fitted), so no side a dancer favoured becomes the style."""
    both = np.concatenate([windows, mirror_windows(windows).astype(windows.dtype)])
    features = _per_clip(torch, both, lambda clips: orientation_histograms(torch, clips.double()), chunk)
    return _style_quantiles(torch, features, np.concatenate([styles, styles]), num_styles, fill=0.0)


def orientation_mismatch(torch, fake, styles, quantiles):
    """The orientation term (--orientation-weight): the spread term's rank matching on the
    clips' limb-orientation histograms: for each style with at least two clips, each bin's
    sorted per-clip shares against the real quantiles at the same ranks, mean absolute
    difference. Where the novelty term pushes a style's poses away from its training
    windows, this holds how often each limb points which way to the style's real spread
    (measured without it: the novelty pop's limbs pointed as ballet's do)."""
    return _rank_mismatch(torch, orientation_histograms(torch, fake), styles, quantiles,
                          lambda ordered, target: (ordered - target).abs())


EXCURSION_SECONDS = 2.0  # how far apart the two frames of an excursion are: a held stance lasts seconds
# Arms only. With the knees and ankles too, an anchored salsa tune sped salsa to 1.38-1.47 x real within
# two epochs: in 64-frame training clips the generated legs travel less over 2 s than the training
# windows' (knees 0.13 against 0.22 torso lengths), in songs as much as real ones (0.26 against 0.23-0.25).
EXCURSION_JOINTS = tuple(JOINT_INDEX[n] for n in ("RElbow", "RWrist", "LElbow", "LWrist"))
# What --anchor-legs-weight holds: the lower body, the path of the mid-hip with it.
ANCHOR_LEG_JOINTS = (MID_HIP, *LIMBS["right_leg"], *LIMBS["left_leg"],
                     *(JOINT_INDEX[n] for n in ("LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel")))


# What --feet-weight holds, and the joints it moves: each ankle's height over its foot and the
# foot's shape (in BONES a joint's bone runs to its parent: shin, heel, big toe, small toe).
FEET_TERM_JOINTS = tuple(JOINT_INDEX[s + n] for s in "LR" for n in ("Ankle", "Heel", "BigToe", "SmallToe"))
FEET_TERM_SPANS = tuple(bone for bone in BONES if bone[0] in FEET_TERM_JOINTS) + FOOT_SPANS
# ... and how far each toe and heel hangs below its ankle in the picture: with the lengths alone a
# tune brought salsa's heels up to the ankle and left its toes hanging (big toe 0.164 torso lengths
# below the ankle, real 0.083), and its lifted feet still pointed 5 degrees further down than real
FEET_TERM_DROPS = tuple((JOINT_INDEX[s + "Ankle"], JOINT_INDEX[s + n]) for s in "LR" for n in ("BigToe", "Heel"))
# The drops are signed (a heel above its ankle is a negative drop) and go through a softplus this
# soft (torso lengths) before the log, so a drop well above it reads as log(drop). With the frames'
# absolute drops a pop tune met real pop's small heel drop (0.011 torso lengths) by raising the left
# heel 0.044 above the ankle, and its lifted feet pointed further down (17.6 -> 19.1 degrees).
DROP_SOFTNESS = 0.01


def anchored_leg_joints(config):
    """The joints --anchor-legs-weight holds: ANCHOR_LEG_JOINTS, less the ankles and feet when
    --feet-weight moves them (one term holding them where the other pulls stalls both)."""
    if config.get("feet_weight", 0.0) > 0:
        return tuple(j for j in ANCHOR_LEG_JOINTS if j not in FEET_TERM_JOINTS)
    return ANCHOR_LEG_JOINTS


def anchored_bones(config):
    """The spans --anchor-bones-weight holds: BODY_BONES, less FEET_TERM_SPANS with --feet-weight."""
    if config.get("feet_weight", 0.0) > 0:
        return tuple(bone for bone in BODY_BONES if bone not in FEET_TERM_SPANS)
    return BODY_BONES


def feet_hold(torch, fake, start, tuned):
    """--anchor-feet-weight: the batch's mean over clips of how far each clip's ankles and feet
    (FEET_TERM_JOINTS) are from the anchor's clip `start` from the same noise: for the other
    styles' clips the mean L1 (summed over x, y) of their positions, for the tuned style's
    (`tuned`, (B,) bool) that of their frame-to-frame moves, so the feet term reshapes the tuned
    style's feet while they step, plant and lift as the anchor's do. Why: with the feet term
    alone salsa's feet bobbed (its kinetic FID 1.18 -> 1.72 x floor) and pop's heels rose
    through the shared weights (its planted-foot frames 742 -> 5-15), which the anchor's L1 over
    all 25 joints hardly saw."""
    feet = list(FEET_TERM_JOINTS)
    ends, anchor = fake[:, :, feet], start[:, :, feet]
    position = (ends - anchor).abs().sum(dim=-1).mean(dim=(1, 2))
    motion = (ends.diff(dim=1) - anchor.diff(dim=1)).abs().sum(dim=-1).mean(dim=(1, 2))
    return torch.where(tuned, motion, position).mean()


def feet_statistics(torch, clips):
    """(B, T, 25, 2) -> (B, len(FEET_TERM_SPANS) + len(FEET_TERM_DROPS)): each span's log mean 2D
    length over the clip, and the log of each toe's and heel's mean height below its ankle (y up),
    softened below DROP_SOFTNESS so that a toe or heel above its ankle reads as less than none."""
    upper = torch.tensor([a for a, _ in FEET_TERM_DROPS], device=clips.device)
    lower = torch.tensor([b for _, b in FEET_TERM_DROPS], device=clips.device)
    drops = (clips[:, :, upper, 1] - clips[:, :, lower, 1]).mean(dim=1)
    soft = torch.nn.functional.softplus(drops / DROP_SOFTNESS) * DROP_SOFTNESS
    return torch.cat([bone_statistics(torch, clips, FEET_TERM_SPANS), torch.log(soft + KINETIC_FLOOR)], dim=1)


def style_feet_quantiles(torch, windows, styles, num_styles, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, features): per style, quantiles 0..1 of the real clips'
    feet_statistics; a style without windows gets zeros."""
    features = _per_clip(torch, windows, lambda clips: feet_statistics(torch, clips.double()), chunk)
    return _style_quantiles(torch, features, styles, num_styles, fill=0.0)


def feet_mismatch(torch, fake, styles, quantiles):
    """The feet term (--feet-weight): the kinetic term's rank matching on feet_statistics."""
    return _rank_mismatch(torch, feet_statistics(torch, fake), styles, quantiles, _log_gap)


def excursion_lag(frames, fps):
    """The excursion's lag in frames: EXCURSION_SECONDS, at most half the clip."""
    return max(1, min(int(round(EXCURSION_SECONDS * fps)), frames // 2))


def excursion_statistics(torch, clips, fps):
    """(B, T, 25, 2) -> (B, len(EXCURSION_JOINTS)): for each elbow and wrist, the log mean
    distance it moves about the mid-hip between frames excursion_lag apart: how far the arms
    travel from a pose within seconds, where the kinetic features see only how fast they move
    from frame to frame (an arm that shakes in place reads as a moving one there, and as a
    held one here)."""
    lag = excursion_lag(clips.shape[1], fps)
    relative = clips[:, :, list(EXCURSION_JOINTS)] - clips[:, :, MID_HIP:MID_HIP + 1]
    step = ((relative[:, lag:] - relative[:, :-lag]) ** 2).sum(dim=-1).add(1e-12).sqrt()
    return torch.log(step.mean(dim=1) + KINETIC_FLOOR)


def style_excursion_quantiles(torch, windows, styles, num_styles, fps, chunk=1024):
    """(num_styles, SPREAD_QUANTILES, len(EXCURSION_JOINTS)): per style, quantiles 0..1 of the
    real clips' excursion_statistics; a style without windows gets zeros."""
    features = _per_clip(torch, windows, lambda clips: excursion_statistics(torch, clips.double(), fps), chunk)
    return _style_quantiles(torch, features, styles, num_styles, fill=0.0)


def excursion_mismatch(torch, fake, styles, quantiles, fps):
    """The excursion term (--excursion-weight): the kinetic term's rank matching on
    excursion_statistics, so a tune can bring a style's arms out of a held frame (measured on
    the check's songs: the shipped salsa's arms travel 0.26 torso lengths over 2 s, real
    salsa's 0.48-0.54)."""
    return _rank_mismatch(torch, excursion_statistics(torch, fake, fps), styles, quantiles, _log_gap)


def _centred(clips):
    """(B, T, 25, 2) -> (B, T * 50): every frame shifted so its mid-hip is the origin,
    flattened: the copy check's distance (core/metrics/copying.py) without the hips' path.
    With the path (the check's anchoring at the first frame) the term was met by travelling
    (the torso's horizontal kinetic energy: squared z-gap to held-out real 40.7, was 11.5);
    on a body-free pose (bone directions) by turning side-on, where 2D shoulder bones shrink
    and their direction is free (shoulders 0.46-0.5 x real width)."""
    return (clips - clips[:, :, MID_HIP:MID_HIP + 1]).reshape(clips.shape[0], -1)


def _nearest(torch, queries, references, chunk=256):
    """RMS distance of each flat query row to its nearest reference row; the nearest is
    chosen without gradients, the distance to it keeps them."""
    out = []
    ref_sq = (references ** 2).sum(dim=1)
    for start in range(0, len(queries), chunk):
        block = queries[start:start + chunk]
        with torch.no_grad():
            nearest = ((block ** 2).sum(dim=1, keepdim=True) + ref_sq[None] - 2.0 * block @ references.T).argmin(dim=1)
        out.append(((block - references[nearest]) ** 2).mean(dim=1).add(1e-12).sqrt())
    return torch.cat(out)


def style_novelty_references(torch, windows, styles, groups, num_styles, quantile):
    """(banks, margins): per style the training windows _centred (None for a style without
    windows or with one group) and the novelty margin, the `quantile` of each window's
    distance to the nearest window of another group (trial)."""
    groups = np.asarray(groups).astype(str)
    banks, margins = [], []
    for s in range(num_styles):
        mine = styles == s
        if len(np.unique(groups[mine])) < 2:
            banks.append(None)
            margins.append(0.0)
            continue
        flat = _centred(torch.from_numpy(windows[mine]))
        style_groups = groups[mine]
        across = np.empty(len(flat))
        for g in np.unique(style_groups):
            own = style_groups == g
            with torch.no_grad():
                across[own] = _nearest(torch, flat[torch.from_numpy(own)], flat[torch.from_numpy(~own)]).numpy()
        banks.append(flat)
        margins.append(float(np.quantile(across, quantile)))
    return banks, margins


def novelty_shortfall(torch, fake, styles, banks, margins):
    """The novelty term (--novelty-weight): for each generated clip of a style with a bank,
    relu(1 - d / margin), d its RMS distance to the nearest training window of the style,
    both _centred; the mean over clips. A copy of a training window scores 1, a clip as
    far from the training set as a typical other trial 0. A smaller or otherwise shaped
    body also looks new to it (measured: torso 0.67 x real): hold the body with
    --body-weight."""
    flat = _centred(fake)
    terms = []
    for s in torch.unique(styles).tolist():
        if banks[s] is None:
            continue
        terms.append(torch.relu(1.0 - _nearest(torch, flat[styles == s], banks[s]) / margins[s]))
    if not terms:
        return fake.sum() * 0.0
    return torch.cat(terms).mean()


def limb_noise(rng, batch, frames):
    """Smooth GP displacements (batch, frames, 25, 2) on elbow/wrist and knee/ankle pairs."""
    out = np.zeros((batch, frames, 25, 2), dtype=np.float32)
    steps = max(2, frames // 16)
    for chain in LIMBS.values():
        coarse = rng.standard_normal((batch, 2, steps)).astype(np.float32)
        t = np.linspace(0, steps - 1, frames)
        smooth = np.stack([np.stack([np.interp(t, np.arange(steps), coarse[b, d]) for d in range(2)], -1)
                           for b in range(batch)])
        for joint in chain[1:]:  # elbow+wrist, knee+ankle move together
            out[:, :, joint] += LIMB_NOISE_STD * smooth
    return out


def balanced_indices(rng, styles, num_styles, count):
    """`count` window indices, each style equally likely, uniform within a style."""
    by_style = [np.nonzero(styles == s)[0] for s in range(num_styles)]
    present = [s for s in range(num_styles) if len(by_style[s])]
    picks = rng.choice(present, size=count)
    return np.array([by_style[s][rng.integers(len(by_style[s]))] for s in picks], dtype=np.int64)


def _distributed():
    import torch.distributed as dist

    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return None
    if not dist.is_initialized():
        import torch

        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
    return dist


class GanTrainer:
    def __init__(self, windows, styles, style_names, config, device="cpu", dist=None, groups=None):
        import torch

        from ..motion.models import Discriminator, Generator, xavier_init

        self.torch = torch
        self.windows = windows.astype(np.float32)
        self.styles = styles.astype(np.int64)
        self.style_names = list(style_names)
        self.config = {**SETTINGS_BEFORE_THEY_EXISTED, **config}
        self.device = torch.device(device)
        self.dist = dist
        self.rank = dist.get_rank() if dist else 0
        self.world = dist.get_world_size() if dist else 1
        torch.manual_seed(config["seed"])
        filter_taps = None
        if self.config["output_filter_share"] > 0:
            from ..motion.output_filter import design_style_filters

            filter_taps, self.filter_cutoffs = design_style_filters(
                self.windows, self.styles, len(style_names), config.get("fps", 24.0), self.config["output_filter_share"])
        self.G = Generator(len(style_names), width=config["width"], version=config.get("architecture", 2),
                           filter_taps=filter_taps, style_norms=self.config["style_norms"],
                           centre_limbs=self.config["centre_limbs"]).to(self.device)
        self.D = Discriminator(len(style_names), width=config["width"]).to(self.device)
        xavier_init(self.G)
        xavier_init(self.D)
        self.g_opt = torch.optim.Adam(self.G.parameters(), lr=self.config["learning_rate"], betas=(0.5, 0.999))
        if config.get("d_optimizer", "sgd") == "adam":
            self.d_opt = torch.optim.Adam(self.D.parameters(), lr=2e-4, betas=(0.5, 0.999))
        else:
            self.d_opt = torch.optim.SGD(self.D.parameters(), lr=2e-4)
        self.tuned_style = None
        self.anchor = None  # --anchor-weight: the starting generator, frozen (start_anchor)
        if self.config["tune_style"] is not None:
            if self.config["anchor_weight"] > 0:
                self.tuned_style = self._tune_whole_generator(self.config["tune_style"])
            else:
                self.tuned_style = self._tune_only_style_rows(self.config["tune_style"])
        elif self.config["anchor_weight"] > 0:
            raise DanceError("--anchor-weight holds the other styles while one is tuned: give --tune-style STYLE")
        self.G_train, self.D_train = self.G, self.D
        self.judge = None  # the style judge of --style-weight, trained by train_style_judge()
        self.judge_opt = None  # --judge-mode adversarial: the judge keeps learning during the run
        self.motion_reference = None
        if self.config["motion_weight"] > 0:
            self.motion_reference = tuple(r.to(self.device) for r in style_motion_reference(
                torch, self.windows, self.styles, len(style_names)))
        self.spread_reference = self._style_reference("spread_weight", style_speed_quantiles)
        self.body_spans = body_term_spans(self.config)
        self.body_reference = self._style_reference(
            "body_weight", lambda *data: style_bone_quantiles(*data, spans=self.body_spans))
        fps = config.get("fps", 24.0)
        self.kinetic_reference = self._style_reference(
            "kinetic_weight", lambda *data: style_kinetic_quantiles(*data, fps))
        self.contact_reference = self._style_reference("contact_weight", style_contact_shares)
        self.novelty_reference = None
        if self.config["novelty_weight"] > 0:
            if groups is None:
                raise DanceError("--novelty-weight needs each training window's trial (groups)")
            banks, margins = style_novelty_references(torch, self.windows, self.styles, groups, len(style_names),
                                                      self.config["novelty_quantile"])
            self.novelty_reference = ([b if b is None else b.to(self.device) for b in banks], margins)
        self.rigidity_reference = self._style_reference("rigidity_weight", style_rigidity_quantiles)
        self.orientation_reference = self._style_reference("orientation_weight", style_orientation_quantiles)
        self.excursion_reference = self._style_reference(
            "excursion_weight", lambda *data: style_excursion_quantiles(*data, fps))
        self.feet_reference = self._style_reference("feet_weight", style_feet_quantiles)
        self.anchored_leg_joints, self.anchored_bones = anchored_leg_joints(self.config), anchored_bones(self.config)
        self.part_mixer = None
        if self.config["part_mix"] > 0:
            if groups is None:
                raise DanceError("--part-mix needs each training window's trial (groups)")
            from .part_mix import PartMixer

            names = self.config["part_mix_styles"] or self.style_names
            unknown = sorted(set(names) - set(self.style_names))
            if unknown:
                raise DanceError(f"--part-mix-styles {' '.join(unknown)}: not a trained style "
                                 f"({', '.join(self.style_names)})")
            self.part_mixer = PartMixer(self.windows, self.styles, groups,
                                        [self.style_names.index(n) for n in names])
        self.spectrum_reference = None
        if self.config["spectrum_weight"] > 0:
            self.spectrum_reference = style_spectra(torch, self.windows, self.styles, len(style_names),
                                                    config.get("fps", 24.0)).to(self.device)
        self.generator_terms = self._generator_terms()
        if dist:
            from torch.nn.parallel import DistributedDataParallel as DDP

            ids = [self.device.index] if self.device.type == "cuda" else None
            self.G_train = DDP(self.G, device_ids=ids)
            self.D_train = DDP(self.D, device_ids=ids)
        self.epoch = 0

    def _generator_terms(self):
        """[(loss name, weight, term(fake, real, clip styles))]: the extra generator losses
        switched on (weight > 0; their references exist then), in the order they are added."""
        torch, fps = self.torch, self.config.get("fps", 24.0)
        terms = (
            ("jerk", "jerk_weight", lambda fake, real, styles: jerk_mismatch(torch, fake, real)),
            ("spectrum", "spectrum_weight",
             lambda fake, real, styles: spectrum_mismatch(torch, fake, styles, self.spectrum_reference, fps)),
            ("motion", "motion_weight",
             lambda fake, real, styles: motion_mismatch(torch, fake, styles, self.motion_reference)),
            ("spread", "spread_weight",
             lambda fake, real, styles: speed_spread_mismatch(torch, fake, styles, self.spread_reference)),
            ("kinetic", "kinetic_weight",
             lambda fake, real, styles: kinetic_mismatch(torch, fake, styles, self.kinetic_reference, fps)),
            ("contact", "contact_weight",
             lambda fake, real, styles: contact_mismatch(torch, fake, styles, self.contact_reference, fps)),
            ("body", "body_weight",
             lambda fake, real, styles: body_mismatch(torch, fake, styles, self.body_reference, self.body_spans)),
            ("novelty", "novelty_weight",
             lambda fake, real, styles: novelty_shortfall(torch, fake, styles, *self.novelty_reference)),
            ("orientation", "orientation_weight",
             lambda fake, real, styles: orientation_mismatch(torch, fake, styles, self.orientation_reference)),
            ("rigidity", "rigidity_weight",
             lambda fake, real, styles: rigidity_mismatch(torch, fake, styles, self.rigidity_reference)),
            ("excursion", "excursion_weight",
             lambda fake, real, styles: excursion_mismatch(torch, fake, styles, self.excursion_reference, fps)),
            ("feet", "feet_weight",
             lambda fake, real, styles: feet_mismatch(torch, fake, styles, self.feet_reference)),
        )
        return [(name, self.config[key], term) for name, key, term in terms if self.config[key] > 0]

    def _tune_only_style_rows(self, name):
        """--tune-style: the generator optimiser gets the style's embedding row alone, and with
        --style-norms its gains and biases after every batch norm (the other styles' rows get
        zero gradients)."""
        torch = self.torch
        index = self._style_index(name)
        for p in self.G.parameters():
            p.requires_grad_(False)
        tuned = [(p, style_axis(n)) for n, p in self.G.named_parameters() if style_axis(n) is not None]
        for p, axis in tuned:
            p.requires_grad_(True)
            self._keep_only_style_gradient(p, axis, index)
        self.g_opt = torch.optim.Adam([p for p, _ in tuned], lr=self.config["tune_learning_rate"],
                                      betas=(0.5, 0.999))
        return index

    def _style_index(self, name):
        if name not in self.style_names:
            raise DanceError(f"--tune-style {name}: the training data has no such style; it has "
                             f"{', '.join(self.style_names)}")
        return self.style_names.index(name)

    def _tune_whole_generator(self, name):
        """--tune-style with --anchor-weight: every shared generator weight learns (the other
        styles are held by the anchor term instead of by freezing), batch norm stays on its
        running statistics. The tuned style's rows learn at --tune-learning-rate, the shared
        weights at --learning-rate: Adam moves every weight by about its rate each step whatever
        the anchor's pull, so the shared weights need a small one for the anchor to hold the
        other styles. The other styles' rows get zero gradients and stay as they are (only the
        anchor pulls on them, and it pulls towards where they are): until 2026-12-24 they learned
        at --tune-learning-rate too, and their steps, not the weight, set how far those styles
        drifted (the anchor L1 sat at 0.025-0.030 for weights 100 to 1000)."""
        index = self._style_index(name)
        rows = [(p, style_axis(n)) for n, p in self.G.named_parameters() if style_axis(n) is not None]
        for p, axis in rows:
            self._keep_only_style_gradient(p, axis, index)
        shared = [p for n, p in self.G.named_parameters() if style_axis(n) is None]
        self.g_opt = self.torch.optim.Adam([{"params": [p for p, _ in rows], "lr": self.config["tune_learning_rate"]},
                                            {"params": shared, "lr": self.config["learning_rate"]}],
                                           betas=(0.5, 0.999))
        return index

    def _keep_only_style_gradient(self, p, axis, index):
        """Zero the gradient of every style's entry of `p` but style `index`'s, so that Adam's
        moments for them stay zero and they never move (an update is m / (sqrt(v) + eps) = 0)."""
        shape = [1] * p.dim()
        shape[axis] = p.shape[axis]
        keep = self.torch.zeros(shape, device=self.device)
        keep.view(-1)[index] = 1.0
        p.register_hook(lambda grad, keep=keep: grad * keep)

    def start_anchor(self, saved=None):
        """The anchor term's reference: a frozen copy of the generator as it is now (the run's
        start), or the `saved` state of the one a resumed run started from."""
        import copy

        self.anchor = copy.deepcopy(self.G).eval()
        if saved is not None:
            self.anchor.load_state_dict(saved)
        for p in self.anchor.parameters():
            p.requires_grad_(False)

    def anchor_clips(self, noise, step_styles):
        """The anchor generator's clips from the same noise and styles (no gradient), as the
        holds compare them: one pass for the whole batch serves every hold."""
        with self.torch.no_grad():
            return self.middle(self.anchor(noise, step_styles))

    def anchor_shortfall(self, fake, start):
        """The anchor's holds on the other styles' clips `fake` against the anchor's `start`:
        {loss name: value} with "anchor" (the mean L1, summed over x, y, between the joints),
        "anchor_orientation" (the mean L1 between their limb-orientation histograms, with
        --anchor-orientation-weight)."""
        torch = self.torch
        out = {"anchor": (fake - start).abs().sum(dim=-1).mean()}
        if self.config["anchor_orientation_weight"] > 0:
            out["anchor_orientation"] = (orientation_histograms(torch, fake)
                                         - orientation_histograms(torch, start)).abs().sum(dim=1).mean()
        return out

    def tuned_anchor_shortfall(self, fake, start):
        """The anchor's holds on the tuned style's own clips `fake` against the anchor's `start`:
        {loss name: value} for --anchor-legs-weight (the mean L1, summed over x, y, between its
        lower-body joints, anchored_leg_joints), --anchor-bones-weight (the mean L1 between each
        anchored_bones span's log mean 2D length over the clip and the anchor's clip's), for
        those switched on."""
        torch = self.torch
        out = {}
        if self.config["anchor_legs_weight"] > 0:
            legs = list(self.anchored_leg_joints)
            out["anchor_legs"] = (fake[:, :, legs] - start[:, :, legs]).abs().sum(dim=-1).mean()
        if self.config["anchor_bones_weight"] > 0:
            out["anchor_bones"] = (bone_statistics(torch, fake, self.anchored_bones)
                                   - bone_statistics(torch, start, self.anchored_bones)).abs().mean()
        return out

    # -- state ---------------------------------------------------------------
    def state(self):
        return {
            "epoch": self.epoch,
            "G": self.G.state_dict(),
            "D": self.D.state_dict(),
            "g_opt": self.g_opt.state_dict(),
            "d_opt": self.d_opt.state_dict(),
            "config": self.config,
            "style_names": self.style_names,
            **({"judge": self.judge.state_dict()} if self.judge is not None else {}),
            **({"judge_opt": self.judge_opt.state_dict()} if self.judge_opt is not None else {}),
            **({"anchor": self.anchor.state_dict()} if self.anchor is not None else {}),
        }

    def load_state(self, state, generator_optimiser=True, new_run=False):
        """`generator_optimiser=False`: keep this trainer's fresh generator optimiser (a
        --tune-style run started from a full run's checkpoint optimises other parameters).
        `new_run`: a run started from the checkpoint (--init-from), which may add the style
        term to a checkpoint trained without it (its judge is then trained afresh)."""
        from ..motion.models import architecture_of

        saved = architecture_of(state["G"])
        if saved != self.G.version:
            raise DanceError(f"this checkpoint holds generator architecture {saved}, the run is set up for "
                             f"{self.G.version}: resume with --architecture {saved}")
        try:
            # strict=False: a checkpoint without style norms may seed a generator with them
            missing, unexpected = self.G.load_state_dict(state["G"], strict=False)
            self.D.load_state_dict(state["D"])
            other_networks = bool(unexpected) or any(not k.endswith(("style_gain", "style_bias")) for k in missing)
        except RuntimeError:  # a tensor of another shape
            other_networks = True
        if other_networks:
            there = state.get("config", {})
            raise DanceError(f"this checkpoint's networks are not the ones this run builds (--width "
                             f"{self.config['width']}, style norms {'on' if self.config['style_norms'] else 'off'}): "
                             f"give the checkpoint's settings (width {there.get('width', '?')}, style norms "
                             f"{'on' if there.get('style_norms') else 'off'})")
        if generator_optimiser:
            # the saved state carries the saved run's rates: this run's count (a tune's rows keep
            # --tune-learning-rate; every resumed tune ran at --learning-rate before 2026-12-23)
            rates = [group["lr"] for group in self.g_opt.param_groups]
            self.g_opt.load_state_dict(state["g_opt"])
            for group, rate in zip(self.g_opt.param_groups, rates):
                group["lr"] = rate
        self.d_opt.load_state_dict(state["d_opt"])
        self.epoch = int(state["epoch"])
        if self.config["anchor_weight"] > 0:  # a resumed run keeps the generator it started from
            self.start_anchor(state.get("anchor") if not new_run else None)
        if self.config["style_weight"] > 0:
            from .style_judge import build_judge, freeze

            if "judge" not in state:
                if new_run:
                    return  # the caller trains this run's judge (train_style_judge)
                raise DanceError("this checkpoint was trained without --style-weight: resume without it")
            judge = build_judge(len(self.style_names), input_filter=self.config["judge_filter"])
            if self.config["judge_mode"] == "adversarial":
                self._set_adversarial_judge(judge, state["judge"])
                self.judge_opt.load_state_dict(state["judge_opt"])
            else:
                judge.load_state_dict(state["judge"])
                self.judge = freeze(judge).to(self.device)

    def _style_reference(self, weight_key, build):
        """A term's real reference, `build(torch, windows, styles, num_styles)` of this run's
        training windows on its device, or None when the term's weight is 0 (off)."""
        if self.config[weight_key] <= 0:
            return None
        return build(self.torch, self.windows, self.styles, len(self.style_names)).to(self.device)

    def load_exported(self, tensors, meta, path):
        """Seed this run's generator with an exported one (read_exported_generator): the only
        record a shipped model keeps. The discriminator, its optimiser and any style judge
        start untrained (see --discriminator-only-until); the epoch count goes on from the
        file's. A file without style norms may seed a generator with them, as a checkpoint may."""
        self.G.load_state_dict(self._exported_generator_state(tensors, meta, path))
        if self.config["anchor_weight"] > 0:
            self.start_anchor()
        self.epoch = int(meta.get("epochs", 0))

    def _exported_generator_state(self, tensors, meta, path):
        """This run's generator state with an exported file's arrays in it, or one clear error
        naming the setting that differs."""
        if list(meta.get("style_names", [])) != self.style_names:
            raise DanceError(f"{path} generates {', '.join(meta.get('style_names', []))}, this run trains "
                             f"{', '.join(self.style_names)}: give --styles to match the file")
        if float(meta.get("width", -1)) != float(self.config["width"]) or \
                int(meta.get("architecture_version", -1)) != int(self.G.version):
            raise DanceError(f"{path} holds a generator of width {meta.get('width')} and architecture "
                             f"{meta.get('architecture_version')}: give --width {meta.get('width')} --architecture "
                             f"{meta.get('architecture_version')}")
        if meta.get("style_norms") and not self.config["style_norms"]:
            raise DanceError(f"{path} has style norms: give --style-norms")
        from ..weights import check_shapes
        from .export import NOT_EXPORTED

        merged = self.G.state_dict()
        unknown = sorted(set(tensors) - set(merged))
        missing = sorted(k for k in set(merged) - set(tensors)
                         if not k.endswith(NOT_EXPORTED + ("style_gain", "style_bias")))
        if unknown or missing:
            what = "its output filter" if "output_filter.taps" in unknown + missing else f"'{(unknown + missing)[0]}'"
            raise DanceError(f"{path} does not match the generator this run builds ({what}): give the file's "
                             f"settings (output filter {meta.get('output_filter', {}).get('power_share', 'none')})")
        check_shapes(path, tensors, {name: merged[name].shape for name in tensors})
        merged.update(tensors)
        return merged

    def anchor_to(self, path):
        """--anchor-from: hold the other styles to the generator in `path` (a checkpoint or an
        exported .npz of this run's network) instead of the starting one."""
        if path.endswith(".npz"):
            from .export import read_exported_generator

            tensors, meta = read_exported_generator(path)
            state = self._exported_generator_state(tensors, meta, path)
        else:
            state = load_checkpoint(path)["G"]
        try:
            self.start_anchor(state)  # a strict load: another network's names or shapes raise
        except RuntimeError:
            raise DanceError(f"{path} holds another generator than the one this run trains: give --anchor-from "
                             "a checkpoint or an exported file of this run's network (same width, architecture "
                             "and style norms)") from None

    def train_style_judge(self, log=None):
        """Train the style judge on this run's training windows (seeded; once per run,
        it is saved with every checkpoint)."""
        from .style_judge import train_judge

        self.judge = train_judge(self.windows, self.styles, len(self.style_names), seed=self.config["seed"],
                                 augment=limb_noise, log=log,
                                 input_filter=self.config["judge_filter"]).to(self.device)
        if self.config["judge_mode"] == "adversarial":
            self._set_adversarial_judge(self.judge)
        return self.judge

    def _set_adversarial_judge(self, judge, saved=None):
        from .style_judge import JUDGE_LEARNING_RATE, add_generated_class

        self.judge = add_generated_class(judge)
        if saved is not None:
            self.judge.load_state_dict(saved)
        self.judge.to(self.device)
        self.judge_opt = self.torch.optim.Adam(self.judge.parameters(), lr=JUDGE_LEARNING_RATE, betas=(0.5, 0.999))

    def judge_step(self, real, fake, styles):
        """One step of the adversarial judge: real clips are their style, generated ones
        the class after the styles. Gradients are averaged over ranks, so every rank keeps
        the same judge. Returns the loss."""
        torch = self.torch
        ce = torch.nn.functional.cross_entropy
        generated = torch.full_like(styles, len(self.style_names))
        self.judge_opt.zero_grad(set_to_none=True)
        loss = ce(self.judge(real), styles) + ce(self.judge(fake.detach()), generated)
        loss.backward()
        if self.dist:
            for p in self.judge.parameters():
                self.dist.all_reduce(p.grad)
                p.grad /= self.world
        self.judge_opt.step()
        return loss.item()

    # -- one step --------------------------------------------------------------
    def step(self, real, real_styles, noise, rng):
        torch = self.torch
        bce = torch.nn.functional.binary_cross_entropy_with_logits
        b = real.shape[0]
        real = torch.from_numpy(real).to(self.device)
        frame_styles = torch.from_numpy(real_styles).to(self.device)[:, None].expand(b, real.shape[1])
        step_styles = frame_styles[:, :1].expand(b, noise.shape[2])  # one style per clip
        noise = torch.from_numpy(noise).to(self.device)
        matched = noise.shape[0] > b  # per-clip candidates: keep the one closest to its real clip
        if matched:
            noise = self.closest_candidates(noise, real, step_styles)
        real_target = torch.from_numpy(rng.uniform(0.7, 1.2, b).astype(np.float32)).to(self.device)
        fake_target = torch.from_numpy(rng.uniform(0.0, 0.3, b).astype(np.float32)).to(self.device)

        fake = self.middle(self.G_train(noise, step_styles))
        self.d_opt.zero_grad(set_to_none=True)
        d_loss = bce(self.D_train(real, frame_styles), real_target) + bce(
            self.D_train(fake.detach(), frame_styles), fake_target)
        d_loss.backward()
        self.d_opt.step()
        if self.epoch < self.config["discriminator_only_until"]:
            losses = {"d": d_loss.item()}
            if self.judge_opt is not None:
                losses["judge"] = self.judge_step(real, fake, frame_styles[:, 0])
            return losses

        self.g_opt.zero_grad(set_to_none=True)
        losses = {"d": d_loss.item()}
        if self.judge_opt is not None:
            losses["judge"] = self.judge_step(real, fake, frame_styles[:, 0])
        g_loss = 0.0
        if self.anchor is not None:  # the other styles' clips answer to the anchor alone
            tuned = frame_styles[:, 0] == self.tuned_style
            start = self.anchor_clips(noise, step_styles)
            holds = self.anchor_shortfall(fake[~tuned], start[~tuned]) if (~tuned).any() else {}
            if tuned.any():
                holds.update(self.tuned_anchor_shortfall(fake[tuned], start[tuned]))
            if self.config["anchor_feet_weight"] > 0:
                holds["anchor_feet"] = feet_hold(torch, fake, start, tuned)
            for name, value in holds.items():
                losses[name] = value.item()
                g_loss = g_loss + self.config[name + "_weight"] * value
            fake, real, frame_styles = fake[tuned], real[tuned], frame_styles[tuned]
            b = fake.shape[0]
        if b:  # (an anchored step may draw no clip of the tuned style)
            adv = bce(self.D_train(fake, frame_styles), torch.ones(b, device=self.device))
            l1 = self.reconstruction(fake, real, frame_styles[:, 0], matched)
            g_loss = g_loss + adv + self.config.get("l1_weight", L1_WEIGHT) * l1
            losses.update(g_adv=adv.item(), l1=l1.item())
        if self.judge is not None and b:
            style = torch.nn.functional.cross_entropy(self.judge(fake), frame_styles[:, 0])
            g_loss = g_loss + self.config["style_weight"] * style
            losses["style"] = style.item()
        for name, weight, term in self.generator_terms if b else ():
            value = term(fake, real, frame_styles[:, 0])
            g_loss = g_loss + weight * value
            losses[name] = value.item()
        g_loss.backward()
        self.g_opt.step()
        bad = [k for k, v in losses.items() if not math.isfinite(v)]
        if bad:
            raise DanceError(f"training diverged at epoch {self.epoch}: loss {bad[0]} is {losses[bad[0]]}; "
                             "lower the learning rate or check the data")
        return losses

    def middle(self, clips):
        """--context-steps: the middle frames of longer generated clips, shifted so the first
        frame's mid-hip is the origin (as in every real window). Identity without context."""
        ctx = self.config["context_steps"] * 16
        if not ctx:
            return clips
        clips = clips[:, ctx:clips.shape[1] - ctx]
        return clips - clips[:, :1, MID_HIP:MID_HIP + 1]

    @contextlib.contextmanager
    def search_mode(self):
        """Generator forward passes that neither train nor perturb it: dropout off,
        batch norm on batch statistics but its running statistics left untouched."""
        torch = self.torch
        norms = [m for m in self.G.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
        drops = [m for m in self.G.modules() if isinstance(m, torch.nn.Dropout) and m.training]
        saved = [(m.momentum, m.num_batches_tracked.clone()) for m in norms]
        for m in norms:
            m.momentum = 0.0
        for m in drops:
            m.eval()
        try:
            with torch.no_grad():
                yield
        finally:
            for m, (momentum, tracked) in zip(norms, saved):
                m.momentum = momentum
                m.num_batches_tracked.copy_(tracked)
            for m in drops:
                m.train()

    def closest_candidates(self, noise, real, step_styles):
        """noise (B*K, C, T), K candidates per real clip -> (B, C, T): for each real clip the
        candidate whose generated clip is closest to it (implicit maximum-likelihood
        estimation)."""
        torch = self.torch
        b = real.shape[0]
        k = noise.shape[0] // b
        with self.search_mode():
            cand = self.middle(self.G(noise, step_styles.repeat_interleave(k, dim=0))).view(b, k, *real.shape[1:])
            pick = (cand - real[:, None]).abs().sum(dim=-1).mean(dim=(2, 3)).argmin(dim=1)  # (B,)
        return noise.view(b, k, *noise.shape[1:])[torch.arange(b, device=noise.device), pick]

    def reconstruction(self, fake, real, styles, matched=False):
        """Mean L1 (paper: sum over x, y; mean over joints and frames) between real and
        generated clips, paired at random or by nearest neighbour within a style.
        `matched`: fake[i] was already chosen for real[i] by the candidate search."""
        if matched or self.config.get("reconstruction", "nearest") == "paired":
            return (fake - real).abs().sum(dim=-1).mean()
        b = fake.shape[0]
        dist = (real[:, None] - fake[None, :]).abs().sum(dim=-1).mean(dim=(2, 3))  # (real, fake)
        other_style = styles[:, None] != styles[None, :]
        dist = dist.masked_fill(other_style, float("inf"))
        return dist.min(dim=1).values.mean() if b else dist.sum()

    def epoch_batches(self, epoch):
        """Deterministic batches for an epoch: (real, styles, noise, rng) per step, this rank's share."""
        cfg = self.config
        rng = np.random.default_rng([cfg["seed"], epoch])
        count = cfg["windows_per_epoch"] - cfg["windows_per_epoch"] % (cfg["batch_size"] * self.world)
        idx = balanced_indices(rng, self.styles, len(self.style_names), count)
        steps = len(idx) // (cfg["batch_size"] * self.world)
        frames = self.windows.shape[1]
        candidates = cfg.get("candidates", 1) if cfg.get("reconstruction", "nearest") == "nearest" else 1
        for s in range(steps):
            step_rng = np.random.default_rng([cfg["seed"], epoch, s, self.rank])
            start = (s * self.world + self.rank) * cfg["batch_size"]
            batch = idx[start:start + cfg["batch_size"]]
            clean = self.windows[batch]
            if self.part_mixer is not None:  # its own draws, so runs without it keep theirs
                mix_rng = np.random.default_rng([cfg["seed"], epoch, s, self.rank, 1])
                clean = self.part_mixer.mix(batch, cfg["part_mix"], mix_rng)
            real = clean + limb_noise(step_rng, len(batch), frames)
            noise = sample_gp_noise(frames // 16 + 2 * cfg["context_steps"], self.G.noise_channels, rng=step_rng,
                                    batch=len(batch) * max(1, candidates))
            yield real, self.styles[batch], noise, step_rng
        return steps

    def train_epoch(self, progress=None):
        torch = self.torch
        epoch = self.epoch
        torch.manual_seed(self.config["seed"] * 100003 + epoch)  # dropout draws
        if self.tuned_style is None:
            self.G.train()
        else:
            self.G.eval()  # the frozen generator as it runs at inference
        self.D.train()
        totals = {}
        n = 0
        steps = self.steps_per_epoch()
        for real, styles, noise, rng in self.epoch_batches(epoch):
            losses = self.step(real, styles, noise, rng)
            n += 1
            for k, v in losses.items():
                totals[k] = totals.get(k, 0.0) + v
            if progress:
                progress.update(epoch + 1, epoch * steps + n, {k: v / n for k, v in totals.items()})
        self.epoch += 1
        return {k: v / max(1, n) for k, v in totals.items()}

    def steps_per_epoch(self):
        cfg = self.config
        return (cfg["windows_per_epoch"] // (cfg["batch_size"] * self.world))

    # -- validation --------------------------------------------------------------
    def validate(self, val_windows, val_styles, seed=12345):
        """L1 to a random real clip of the same style (the training term) and the mean
        joint speed of generated vs real clips per style, in body units per frame."""
        torch = self.torch
        if val_windows is None or len(val_windows) == 0:
            return {}
        self.G.eval()
        rng = np.random.default_rng(seed)
        report = {}
        with torch.no_grad():
            for s, name in enumerate(self.style_names):
                real = val_windows[val_styles == s]
                if not len(real):
                    continue
                count = min(32, len(real))
                noise = sample_gp_noise(real.shape[1] // 16 + 2 * self.config["context_steps"], self.G.noise_channels,
                                        rng=rng, batch=count)
                st = torch.full((count, noise.shape[2]), s, dtype=torch.long, device=self.device)
                fake = self.middle(self.G(torch.from_numpy(noise).to(self.device), st)).cpu().numpy()
                pick = real[rng.integers(len(real), size=count)]
                report[name] = {
                    "l1": float(np.abs(fake - pick).sum(-1).mean()),
                    "speed_generated": float(np.linalg.norm(np.diff(fake, axis=1), axis=-1).mean()),
                    "speed_real": float(np.linalg.norm(np.diff(real, axis=1), axis=-1).mean()),
                    "pose_std_generated": float(fake.std(axis=0).mean()),
                    "pose_std_real": float(real.std(axis=0).mean()),
                }
        return report


def save_checkpoint(trainer, run_dir):
    state = trainer.state()
    return write_atomically(os.path.join(run_dir, CHECKPOINT), lambda tmp: trainer.torch.save(state, tmp))


def load_checkpoint(path):
    import torch

    if os.path.isdir(path):
        path = os.path.join(path, CHECKPOINT)
    elif not os.path.exists(path) and os.path.exists(path + ".pt"):
        path = path + ".pt"
    if not os.path.isfile(path):
        raise DanceError(f"no checkpoint at {path}: give a run folder or its {CHECKPOINT}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise DanceError(f"cannot read checkpoint {path}: {exc}") from None


def parse_yaws(text):
    try:
        yaws = tuple(float(y) for y in str(text).split(",") if y.strip())
    except ValueError:
        raise DanceError(f"--yaws must be comma-separated degrees, e.g. 0,20,-20; got '{text}'") from None
    if not yaws:
        raise DanceError("--yaws needs at least one angle")
    return yaws


def _load_data(args, cache_dir):
    from ..data.dataset import build_motion_windows

    common = dict(styles=args.styles, fps=args.fps, normalisation=args.normalisation,
                  seed=args.seed, stride=args.stride, split_rule=args.split, cache_dir=cache_dir,
                  yaws=parse_yaws(args.yaws))
    train = build_motion_windows(args.data, split="train", **common)
    val = build_motion_windows(args.data, split="val", **common)
    return train, val


def _prepare_style_judge(trainer, val, run_dir, rank):
    """Train the run's style judge (every rank the same, seeded) and log its recall on the
    validation windows: the most the style loss can teach."""
    from .style_judge import judge_accuracy

    say = (lambda text: print(text, file=sys.stderr)) if rank == 0 else None
    trainer.train_style_judge(log=say)
    if rank != 0 or not len(val.windows):
        return
    recall = judge_accuracy(trainer.judge, val.windows, val.styles)
    named = {val.style_names[s]: round(r, 3) for s, r in recall.items()}
    print(f"style judge recall on the validation windows: {named}", file=sys.stderr)
    with open(os.path.join(run_dir, LOG), "a") as f:
        f.write(json.dumps({"style_judge_val_recall": named}) + "\n")


def run(args):
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    for option, weight in (("--style-weight", args.style_weight), ("--jerk-weight", args.jerk_weight),
                           ("--spectrum-weight", args.spectrum_weight), ("--motion-weight", args.motion_weight),
                           ("--spread-weight", args.spread_weight), ("--kinetic-weight", args.kinetic_weight),
                           ("--contact-weight", args.contact_weight), ("--novelty-weight", args.novelty_weight),
                           ("--body-weight", args.body_weight), ("--orientation-weight", args.orientation_weight),
                           ("--rigidity-weight", args.rigidity_weight),
                           ("--excursion-weight", args.excursion_weight), ("--feet-weight", args.feet_weight)):
        if weight < 0:
            raise DanceError(f"{option} must be 0 (off) or positive, got {weight}")
    if args.judge_mode != "frozen" and args.style_weight <= 0:
        raise DanceError(f"--judge-mode {args.judge_mode} is the style judge's: give it with --style-weight W (W > 0)")
    if not 0.0 <= args.output_filter_share < 1.0:
        raise DanceError(f"--output-filter must be 0 (none) or a share of real velocity power below 1, e.g. 0.99; "
                         f"got {args.output_filter_share}")
    if not 0.0 <= args.novelty_quantile <= 1.0:
        raise DanceError(f"--novelty-quantile must be between 0 and 1, got {args.novelty_quantile}")
    if not 0.0 <= args.part_mix <= 1.0:
        raise DanceError(f"--part-mix must be a share between 0 (off) and 1, got {args.part_mix}")
    if args.discriminator_only_until < 0:
        raise DanceError(f"--discriminator-only-until must be an epoch (0 = off), got {args.discriminator_only_until}")
    if args.context_steps < 0:
        raise DanceError(f"--context-steps must be 0 or more, got {args.context_steps}")
    if args.candidates < 1:
        raise DanceError(f"--candidates must be 1 or more, got {args.candidates}")
    if args.init_from and args.resume:
        raise DanceError("--init-from starts a new run from a checkpoint and --resume continues this one: give one")
    for flag, rate in (("--learning-rate", args.learning_rate), ("--tune-learning-rate", args.tune_learning_rate)):
        if not rate > 0:
            raise DanceError(f"{flag} must be positive, got {rate}")
    if args.anchor_weight < 0 or (args.anchor_weight > 0 and not args.tune_style):
        raise DanceError(f"--anchor-weight holds the other styles while one is tuned: give it with --tune-style "
                         f"STYLE and a positive weight (0 = off), got {args.anchor_weight}")
    for option, weight, what in (
            ("--anchor-orientation-weight", args.anchor_orientation_weight, "the other styles' limb orientations"),
            ("--anchor-legs-weight", args.anchor_legs_weight, "the tuned style's legs"),
            ("--anchor-bones-weight", args.anchor_bones_weight, "the tuned style's bone lengths"),
            ("--anchor-feet-weight", args.anchor_feet_weight, "every style's feet")):
        if weight < 0 or (weight > 0 and not args.anchor_weight > 0):
            raise DanceError(f"{option} holds {what} in an anchored tune, on top of its anchor: give it with "
                             f"--anchor-weight W and a positive weight (0 = off), got {weight}")
    if args.anchor_from and not (args.anchor_weight > 0 and (args.init_from or args.resume)):
        raise DanceError("--anchor-from is the generator an anchored tune holds the other styles to: give it with "
                         "--anchor-weight W and --init-from (a resumed run keeps the anchor it started with)")
    if args.anchor_from and not os.path.exists(args.anchor_from):
        raise DanceError(f"--anchor-from {args.anchor_from}: no such file (give a checkpoint, a run folder or an "
                         "exported .npz)")
    if args.tune_style and not (args.init_from or args.resume):
        raise DanceError(f"--tune-style {args.tune_style} tunes a trained generator: give its checkpoint with "
                         "--init-from RUN/epochs/epN.pt (or an exported .npz)")
    dist = _distributed()
    rank = dist.get_rank() if dist else 0
    os.makedirs(args.out, exist_ok=True)
    ckpt_path = os.path.join(args.out, CHECKPOINT)
    if os.path.exists(ckpt_path) and not args.resume:
        raise DanceError(f"{args.out} already holds a run: pass --resume to continue it, or choose another --out")
    train, val = _load_data(args, args.cache or os.path.join(args.out, "cache"))
    if args.style_weight > 0 and len(np.unique(train.styles)) < 2:
        raise DanceError(f"--style-weight needs training windows of at least 2 styles, {args.data} gives "
                         f"{', '.join(train.style_names)}: add styles or leave --style-weight out")
    config = {
        "seed": args.seed, "batch_size": args.batch_size, "windows_per_epoch": args.windows_per_epoch,
        "width": args.width, "normalisation": args.normalisation, "fps": args.fps, "stride": args.stride,
        "data": os.path.abspath(args.data), "styles": list(train.style_names),
        "reconstruction": args.reconstruction, "l1_weight": args.l1_weight, "yaws": list(parse_yaws(args.yaws)),
        "candidates": args.candidates, "d_optimizer": args.d_optimizer, "architecture": args.architecture,
        "style_weight": args.style_weight, "judge_filter": args.judge_filter, "judge_mode": args.judge_mode,
        "jerk_weight": args.jerk_weight,
        "spectrum_weight": args.spectrum_weight, "output_filter_share": args.output_filter_share,
        "motion_weight": args.motion_weight, "context_steps": args.context_steps, "split": args.split,
        "spread_weight": args.spread_weight, "kinetic_weight": args.kinetic_weight,
        "contact_weight": args.contact_weight, "tune_style": args.tune_style,
        "learning_rate": args.learning_rate, "tune_learning_rate": args.tune_learning_rate,
        "style_norms": args.style_norms,
        "novelty_weight": args.novelty_weight, "novelty_quantile": args.novelty_quantile,
        "body_weight": args.body_weight, "part_mix": args.part_mix, "part_mix_styles": args.part_mix_styles,
        "centre_limbs": args.centre_limbs, "orientation_weight": args.orientation_weight,
        "discriminator_only_until": args.discriminator_only_until, "rigidity_weight": args.rigidity_weight,
        "excursion_weight": args.excursion_weight,
        "anchor_weight": args.anchor_weight,
        "anchor_from": os.path.abspath(args.anchor_from) if args.anchor_from else None,
        "anchor_orientation_weight": args.anchor_orientation_weight,
        "anchor_legs_weight": args.anchor_legs_weight,
        "anchor_bones_weight": args.anchor_bones_weight,
        "feet_weight": args.feet_weight,
        "anchor_feet_weight": args.anchor_feet_weight,
    }
    if torch.cuda.is_available():
        local = int(os.environ.get("LOCAL_RANK", "0"))
        device = f"cuda:{local}"
        torch.cuda.set_device(local)
    else:
        device = "cpu"
    trainer = GanTrainer(train.windows, train.styles, train.style_names, config, device=device, dist=dist,
                         groups=train.clip_ids)
    if args.resume:
        state = load_checkpoint(ckpt_path)
        saved = {**SETTINGS_BEFORE_THEY_EXISTED, **state["config"]}
        if saved != config:
            diff = sorted(k for k in config if saved.get(k) != config[k])
            raise DanceError(f"--resume with different settings than the run in {args.out}: {', '.join(diff)}")
        trainer.load_state(state)
    elif args.init_from:
        if args.init_from.endswith(".npz"):
            from .export import read_exported_generator

            tensors, meta = read_exported_generator(args.init_from)
            trainer.load_exported(tensors, meta, args.init_from)
            there = {"meta_there": {k: v for k, v in meta.items() if k != "equaliser"}}
        else:
            state = load_checkpoint(args.init_from)
            trainer.load_state(state, generator_optimiser=args.tune_style is None, new_run=True)
            there = {"config_there": state.get("config", {})}
        if args.anchor_from:
            trainer.anchor_to(args.anchor_from)
        if rank == 0:
            with open(os.path.join(args.out, "init.json"), "w") as f:
                json.dump({"init_from": os.path.abspath(args.init_from), "epoch": trainer.epoch, **there}, f, indent=2)
    if rank == 0:
        with open(os.path.join(args.out, "config.json"), "w") as f:
            json.dump(config, f, indent=2)
        print(f"training on {len(train.windows)} windows ({', '.join(train.style_names)}), "
              f"{len(val.windows)} validation windows, device {device}, world {trainer.world}", file=sys.stderr)
    if args.style_weight > 0 and trainer.judge is None:  # a new run, or --init-from a checkpoint without a judge
        _prepare_style_judge(trainer, val, args.out, rank)
    start = time.time()
    progress = Progress(args.epochs * trainer.steps_per_epoch(), enabled=rank == 0,
                        first_step=trainer.epoch * trainer.steps_per_epoch(),
                        budget_seconds=args.max_minutes * 60 if args.max_minutes else None)
    while trainer.epoch < args.epochs:
        t0 = time.time()
        losses = trainer.train_epoch(progress)
        if rank == 0:
            path = save_checkpoint(trainer, args.out)
            if args.keep_every and trainer.epoch % args.keep_every == 0:
                os.makedirs(os.path.join(args.out, "epochs"), exist_ok=True)
                shutil.copyfile(path, os.path.join(args.out, "epochs", f"ep{trainer.epoch}.pt"))
            record = {"epoch": trainer.epoch, "seconds": round(time.time() - t0, 2), **losses}
            if trainer.epoch % 5 == 0 or trainer.epoch == args.epochs:
                record["val"] = trainer.validate(val.windows, val.styles)
            with open(os.path.join(args.out, LOG), "a") as f:
                f.write(json.dumps(record) + "\n")
        if args.max_minutes and time.time() - start > args.max_minutes * 60:
            if rank == 0:
                print(f"\nstopping after epoch {trainer.epoch}: --max-minutes {args.max_minutes} reached",
                      file=sys.stderr)
            break
    if rank == 0:
        progress.update(trainer.epoch, trainer.epoch * trainer.steps_per_epoch(), losses if trainer.epoch else {},
                        final=True)
        print(f"checkpoint: {ckpt_path}", file=sys.stderr)
    if dist:
        dist.destroy_process_group()
    return 0
