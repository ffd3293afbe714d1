"""Two evaluations of the same real data, compared repeat by repeat.

`python -m core evaluate` trains its ST-GCN style classifier afresh in each repeat (seed + r),
so with the same real data, seed and epochs repeat r of two weights files uses the same
classifier: their FID, GAN-train and GAN-test can be compared pair by pair, which takes the
classifier's own spread (FID sd 0.1-3 between repeats) out of the difference. Each figure is
read as its distance to that repeat's real figure (FID against `fid_real`, the accuracies
against `real_accuracy`), so "nearer real" is better whichever side real lies on.

Kinetic FID has no classifier and no repeats: it is compared as a ratio."""

import math

from ..errors import DanceError

FIGURES = {"fid": "fid_real", "gan_test": "real_accuracy", "gan_train": "real_accuracy"}


def _repeats(metrics, name):
    try:
        return metrics["learned"]["per_repeat"]
    except (KeyError, TypeError):
        raise DanceError(f"{name} has no learned-feature repeats (learned.per_repeat): evaluate it with "
                         "python -m core evaluate, without --no-learned") from None


def _check_paired(candidate, baseline):
    a, b = candidate.get("settings", {}), baseline.get("settings", {})
    for key in ("seed", "epochs", "reference", "shrinkage"):
        if a.get(key) != b.get(key):
            raise DanceError(f"the evaluations differ in {key} ({a.get(key)} against {b.get(key)}): their repeats "
                             "train different classifiers; evaluate both with the same settings")


def paired_differences(candidate, baseline, styles=None, figures=tuple(FIGURES)):
    """candidate, baseline: the dicts of two `evaluate` metrics.json files. Returns
    {style: {figure: dict(n, candidate, baseline, real, difference, se)}}, where
    `difference` is the mean over paired repeats of |cand - real| - |base - real|
    (positive: the candidate is further from real) and `se` its standard error."""
    _check_paired(candidate, baseline)
    cand, base = _repeats(candidate, "the candidate"), _repeats(baseline, "the baseline")
    n = min(len(cand), len(base))
    if n < 2:
        raise DanceError(f"{n} paired repeat(s): a standard error needs at least 2 (evaluate with --repeats 2 or more)")
    common = [s for s in cand[0]["per_style"] if s in base[0]["per_style"]]
    if styles:
        unknown = [s for s in styles if s not in common]
        if unknown:
            raise DanceError(f"style {', '.join(unknown)} is not in both evaluations (they have {', '.join(common)})")
        common = list(styles)
    out = {}
    for style in common:
        out[style] = {}
        for figure in figures:
            reference = FIGURES[figure]
            rows = []
            for r in range(n):
                c, b = cand[r]["per_style"][style], base[r]["per_style"][style]
                if not math.isclose(c[reference], b[reference], rel_tol=1e-9, abs_tol=1e-12):
                    raise DanceError(f"repeat {r + 1}: the real {reference} differs ({c[reference]:.6g} against "
                                     f"{b[reference]:.6g}), so the two evaluations did not see the same real data "
                                     "or classifier; evaluate both against the same --real and --reference")
                rows.append((c[figure], b[figure], c[reference]))
            d = [abs(c - real) - abs(b - real) for c, b, real in rows]
            mean = sum(d) / n
            sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1))
            out[style][figure] = {
                "n": n,
                "candidate": sum(r[0] for r in rows) / n,
                "baseline": sum(r[1] for r in rows) / n,
                "real": sum(r[2] for r in rows) / n,
                "difference": mean,
                "se": sd / math.sqrt(n),
            }
    return out


def verdict(entry, z=2.0):
    """'further from real', 'nearer real' or 'no measurable difference' at z standard errors."""
    if entry["difference"] >= z * entry["se"] and entry["difference"] > 0:
        return "further from real"
    if entry["difference"] <= -z * entry["se"] and entry["difference"] < 0:
        return "nearer real"
    return "no measurable difference"


def kinetic_ratios(candidate, baseline):
    """{style: (candidate, baseline, candidate / baseline)} of the kinetic FID."""
    a, b = candidate.get("kinetic_fid", {}), baseline.get("kinetic_fid", {})
    return {s: (a[s]["generated"], b[s]["generated"], a[s]["generated"] / b[s]["generated"])
            for s in a if s in b and b[s]["generated"] > 0}
