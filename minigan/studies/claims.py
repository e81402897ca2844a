"""The paper's claims, one verdict each: what a study measured against what the paper says.

Every study turns its runs into `Claim`s (`Study.claims`): the claim, the paper's figure, the number
measured here (mean ± std over seeds) and a verdict word. The verdicts follow one rule, so that no
claim is judged more kindly than another: two settings differ "clearly" only when their means are
further apart than the sum of their seed stds (`summary.separation`); a difference inside that is
"not resolved" at this number of seeds, whichever way the means lean.

`write_claims` puts them into the study's folder as `claims.json` (read by `readme_table`, which
fills the README's results table) beside the summary.
"""

import dataclasses
import json
import math

from minigan.studies.stats import fmt, mean_std

YES, NO, UNRESOLVED, PARTLY = "yes", "no", "not resolved", "partly"
RULE = (
    "Verdicts use one rule for every claim: two settings differ when their means are further apart "
    "than the sum of their seed stds; a difference inside that is *not resolved* at this number of seeds."
)


@dataclasses.dataclass(frozen=True)
class Claim:
    """One row of the README's results table."""

    claim: str  # what the paper finds, in a few words
    figure: str  # where (e.g. "Fig. 7")
    measured: str  # the number here, mean ± std over seeds
    holds: str  # YES, NO, UNRESOLVED or PARTLY, then a few words of why
    command: str  # the study that measures it


def ms(values, spec=".3g"):
    """'mean ± std' of `values` (finite ones), for a table cell."""
    m, s = mean_std(values)
    return f"{fmt(m, spec)} ± {fmt(s, spec.lstrip('+'))}"


def clearly_lower(a, b):
    """YES when the values `a` are lower than `b` by more than the two seed stds, UNRESOLVED when
    lower inside them or with one seed on a side (no spread to judge by), NO when not lower (or
    nothing finite to compare)."""
    (ma, sa), (mb, sb) = mean_std(a), mean_std(b)
    if not (math.isfinite(ma) and math.isfinite(mb)) or ma >= mb:
        return NO
    one_seed = min(_n_finite(a), _n_finite(b)) < 2
    return YES if mb - ma > sa + sb and not one_seed else UNRESOLVED


def in_seeds(count, total, rule):
    """The verdict of a claim judged seed by seed: YES if it holds in every seed, PARTLY in some,
    NO in none; `rule` (the per-seed test, in words) follows the count."""
    if count == total:
        return f"{YES}: in every seed {rule}"
    if count:
        return f"{PARTLY}: in {count} of {total} seeds {rule}"
    return f"{NO}: in no seed {rule}"


def _n_finite(values):
    return sum(v is not None and math.isfinite(v) for v in values)


def lowest(groups, key="fid_average"):
    """[(label, mean, std, values)] of the settings' final `key`, lowest mean first (finite only)."""
    stats = []
    for setting, runs in groups:
        values = [r["final"].get(key) for r in runs]
        m, s = mean_std(values)
        if math.isfinite(m):
            stats.append((setting.label, m, s, values))
    return sorted(stats, key=lambda t: t[1])


def best_of(groups, expected, what="final class-average FID"):
    """A Claim's (measured, holds) for "`expected` ends with the lowest FID" over the sweep `groups`."""
    stats = lowest(groups)
    if not stats:
        return "no finite FID", NO
    measured = ", ".join(f"{lab} {fmt(m)} ± {fmt(s)}" for lab, m, s, _ in stats)
    best = stats[0]
    if best[0] != expected:
        theirs = next((t for t in stats if t[0] == expected), None)
        if theirs is None or clearly_lower(best[3], theirs[3]) == YES:
            return measured, f"{NO}: {best[0]} has the lowest {what}"
        # Lower, but inside the stds: the same rule as when the expected setting leads.
        return measured, f"{UNRESOLVED}: {best[0]} is lowest, {expected} inside the seed stds"
    if len(stats) == 1:
        return measured, UNRESOLVED
    verdict = clearly_lower(best[3], stats[1][3])
    return measured, YES if verdict == YES else f"{UNRESOLVED}: {expected} is lowest, inside the seed stds"


def all_similar(groups, key="fid_average"):
    """A Claim's (measured, holds) for "the settings end with similar `key`": YES when no two are
    separated by their seed stds, else NO naming the widest gap."""
    stats = lowest(groups, key)
    if len(stats) < 2:
        return "fewer than two settings with a finite FID", NO
    measured = ", ".join(f"{lab} {fmt(m)} ± {fmt(s)}" for lab, m, s, _ in stats)
    low, high = stats[0], stats[-1]
    if clearly_lower(low[3], high[3]) == YES:
        return measured, f"{NO}: {low[0]} ends clearly below {high[0]} ({fmt(high[1] / low[1])}x)"
    return measured, f"{YES}: no two settings are separated by their seed stds"


def at_evaluation(record, index, key="fid_average"):
    """`key` at the run's `index`-th evaluation (NaN if the run has fewer)."""
    curve = record["curve"]
    value = curve[index].get(key) if index < len(curve) else None
    return float("nan") if value is None else float(value)


def write_claims(path, claims):
    path.write_text(json.dumps([dataclasses.asdict(c) for c in claims], indent=1) + "\n")


def read_claims(path):
    return [Claim(**c) for c in json.loads(path.read_text())]


def markdown(claims):
    """The claims as markdown lines, for a study's summary."""
    lines = ["| claim | paper | measured here (mean ± std) | holds here? |", "|---|---|---|---|"]
    lines += [f"| {c.claim} | {c.figure} | {c.measured} | {c.holds} |" for c in claims]
    return lines
