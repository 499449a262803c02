"""Evidence on a test split: per-scene scores, paired comparisons with their uncertainty.

Input: records, one per (label, scene), with at least ``label``, ``scene``, ``bad2`` (bad-2 on
non-occluded pixels, %, at the working resolution), ``corr``, ``density`` (%) and ``seconds``.
A **comparison** of two labels uses the scenes both have: per-scene wins and losses, and the
mean difference of bad-2 with

* a 95 % **cluster bootstrap** interval: scenes of one family (:func:`stereomatch.protocol.family`:
  Baby1-3 are Baby) are not independent, so whole families are resampled (percentile interval
  of the pooled mean, 9999 resamples, a fixed seed so that a rerun gives the same interval);
* an **exact sign-flip test** (a permutation test of the paired differences): under "no
  difference" each family's summed difference is as likely negative as positive, so the
  two-sided p-value is the share of the 2^k sign patterns of the k families whose mean is at
  least as far from 0 as the one observed (exact up to 16 families, 2^16 patterns; Monte Carlo
  with 65536 draws beyond). With 5 families the smallest p is 2/32 = 0.0625: five wins out of
  five scenes cannot reject at 5 %, however large the differences;
* **Holm's correction** over the comparisons of one split (:func:`holm`).

A difference is **better** or **worse** only when the corrected test rejects at 5 % *and* the
interval excludes 0; otherwise it is a **tie**: the scenes do not tell the two apart.

Units: bad-δ thresholds are in pixels at the working resolution. bad-2 at MiddEval3 quarter
size is 8 px at full size, and at the 2005/2006 third size 6 px at full size; MiddEval3's own
tables apply their thresholds at full resolution, so these percentages are not theirs. Holes:
every metric is computed on the map with its holes filled from the background
(:mod:`stereomatch.metrics`), so no ranking rewards leaving pixels out; density says how many
pixels a method estimated itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["by_label", "summary", "paired", "sign_flip", "cluster_interval", "ratio_interval", "holm", "comparisons",
           "results_markdown", "forest_plot", "VERDICT_RULE"]  # fmt: skip

SEED = 0
CONFIDENCE = 0.95
ALPHA = 0.05
#: Up to this many clusters the sign-flip test enumerates every sign pattern.
EXACT_CLUSTERS = 16
RESAMPLES = 9999

#: The rule the tables state under every comparison.
VERDICT_RULE = (
    "verdict: better / worse only when the exact sign-flip test over scene families, Holm-corrected over the "
    "split's comparisons, rejects at 5 % and the 95 % cluster-bootstrap interval excludes 0; otherwise tie "
    "(with k families the smallest possible p is 2 / 2^k: 0.0625 for 5)"
)


def _clusters(d: np.ndarray, clusters: Sequence | None) -> tuple[np.ndarray, np.ndarray]:
    """(sum of d, scene count) per cluster (each scene its own cluster when None), in a fixed order."""
    keys = list(range(d.size)) if clusters is None else list(clusters)
    order = sorted(set(keys), key=str)
    sums = np.array([d[[k == c for k in keys]].sum() for c in order], float)
    sizes = np.array([sum(k == c for k in keys) for c in order], float)
    return sums, sizes


def sign_flip(d: Sequence[float], clusters: Sequence | None = None, seed: int = SEED) -> float:
    """Two-sided p-value of the exact sign-flip (permutation) test that the paired differences
    ``d`` have mean 0, flipping whole clusters (scene families) together.

    The statistic is the pooled mean, sum of d / n; under the null each cluster's sum is
    symmetric about 0. Exact over the 2^k sign patterns for k <= :data:`EXACT_CLUSTERS`
    clusters, else 65536 random patterns (plus the observed one). A cluster whose differences
    sum to 0 cannot move the statistic; all of them at 0 gives p = 1.
    """
    d = np.asarray(d, float)
    if d.size == 0:
        return float("nan")
    sums, _ = _clusters(d, clusters)
    obs = abs(sums.sum())
    k = sums.size
    if k <= EXACT_CLUSTERS:
        signs = 1 - 2 * ((np.arange(2**k)[:, None] >> np.arange(k)[None, :]) & 1)
    else:
        rng = np.random.default_rng(seed)
        signs = np.vstack([np.ones(k), rng.choice((-1.0, 1.0), (65536, k))])
    stats = np.abs(signs @ sums)
    return float(np.mean(stats >= obs - 1e-12 * max(1.0, obs)))


def cluster_interval(d: Sequence[float], clusters: Sequence | None = None, seed: int = SEED,
                     confidence: float = CONFIDENCE) -> tuple[float, float]:  # fmt: skip
    """Percentile bootstrap interval of the pooled mean of ``d``, resampling whole clusters
    (families) with replacement; (mean, mean) when there is nothing to resample."""
    d = np.asarray(d, float)
    sums, sizes = _clusters(d, clusters)
    mean = float(d.mean()) if d.size else float("nan")
    if sums.size < 2:
        return mean, mean
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, sums.size, (RESAMPLES, sums.size))
    boot = sums[pick].sum(axis=1) / sizes[pick].sum(axis=1)
    lo, hi = np.quantile(boot, [(1 - confidence) / 2, 1 - (1 - confidence) / 2])
    return float(lo), float(hi)


def ratio_interval(ours: Sequence[float], ref: Sequence[float], clusters: Sequence | None = None, seed: int = SEED,
                   confidence: float = CONFIDENCE) -> tuple[float, float, float]:  # fmt: skip
    """The ratio of the pooled means, ``mean(ours) / mean(ref)`` over paired scenes, with its
    percentile bootstrap interval resampling whole clusters (families) with replacement, both
    members of a pair together: (ratio, lo, hi); (ratio, ratio, ratio) with fewer than two
    clusters."""
    a, b = np.asarray(ours, float), np.asarray(ref, float)
    ratio = float(a.sum() / b.sum()) if b.size and b.sum() else float("nan")
    sa, _ = _clusters(a, clusters)
    sb, _ = _clusters(b, clusters)
    if sa.size < 2:
        return ratio, ratio, ratio
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, sa.size, (RESAMPLES, sa.size))
    boot = sa[pick].sum(axis=1) / sb[pick].sum(axis=1)
    lo, hi = np.quantile(boot, [(1 - confidence) / 2, 1 - (1 - confidence) / 2])
    return ratio, float(lo), float(hi)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (same order as given; NaN stays NaN)."""
    p = np.asarray(pvalues, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    running = 0.0
    for i, j in enumerate(order):
        running = max(running, min(1.0, (m - i) * p[j]))
        out[j] = running
    return out.tolist()


def by_label(records: Sequence[Mapping]) -> dict[str, dict[str, Mapping]]:
    """label -> scene -> record."""
    out: dict[str, dict[str, Mapping]] = {}
    for r in records:
        out.setdefault(r["label"], {})[r["scene"]] = r
    return out


#: The per-scene fields :func:`summary` averages where the records carry them (the protocol's
#: metrics: benchmarks/bench_protocol.py ``record``).
SUMMARY_FIELDS = ("bad0.5", "bad1", "bad2", "bad4", "avgerr", "rms", "A90", "bad1_full", "bad2_full", "bad4_full",
                  "avgerr_full", "rms_full", "corr", "density", "filled", "seconds", "seconds_per_mp",
                  "seconds_per_gd")  # fmt: skip


def summary(records: Sequence[Mapping]) -> list[dict]:
    """Per label: scenes and the mean of every :data:`SUMMARY_FIELDS` field the records carry
    (NaN where they carry none; corr ignores NaN); best bad-2 first."""
    rows = []
    for label, per in by_label(records).items():
        vals = list(per.values())
        row = dict(label=label, scenes=len(vals))
        for k in SUMMARY_FIELDS:
            xs = [float(v[k]) for v in vals if k in v and v[k] is not None]
            if len(xs) < len(vals):
                row[k] = float("nan")
            else:
                row[k] = float(np.nanmean(xs)) if k == "corr" else float(np.mean(xs))
        rows.append(row)
    return sorted(rows, key=lambda r: r["bad2"])


def paired(a: Sequence[float], b: Sequence[float], seed: int = SEED, clusters: Sequence | None = None,
           p_adjusted: float | None = None) -> dict:  # fmt: skip
    """Mean of ``a - b`` over paired scenes, its cluster-bootstrap interval, the sign-flip test,
    wins/ties/losses of a.

    Parameters
    ----------
    a, b : sequence of float
        Per-scene scores (bad-2, lower is better), paired.
    clusters : sequence, optional
        Per-scene cluster (family) labels; default: every scene its own.
    p_adjusted : float, optional
        The p-value after a correction over several comparisons (:func:`holm`); default: this
        comparison's own.

    Returns
    -------
    dict with ``n``, ``clusters`` (their count), ``mean``, ``lo``, ``hi``, ``p`` (sign-flip),
    ``p_adj``, ``wins`` (scenes where a is lower, i.e. better bad-2), ``losses``, ``even``, and
    ``verdict``: 'better' / 'worse' when ``p_adj`` < 5 % and the interval excludes 0 (below /
    above it), else 'tie'.
    """
    d = np.asarray(a, float) - np.asarray(b, float)
    n = d.size
    mean = float(d.mean()) if n else float("nan")
    lo, hi = cluster_interval(d, clusters, seed)
    p = sign_flip(d, clusters, seed)
    p_adj = p if p_adjusted is None else float(p_adjusted)
    rejects = np.isfinite(p_adj) and p_adj < ALPHA
    verdict = "better" if rejects and hi < 0 else "worse" if rejects and lo > 0 else "tie"
    k = len(set(clusters)) if clusters is not None else n
    return dict(n=n, clusters=k, mean=mean, lo=lo, hi=hi, p=p, p_adj=p_adj, wins=int((d < 0).sum()),
                losses=int((d > 0).sum()), even=int((d == 0).sum()), verdict=verdict)  # fmt: skip


def comparisons(records: Sequence[Mapping], ours: Sequence[str], peers: Sequence[str],
                family=None, metric: str = "bad2") -> list[dict]:  # fmt: skip
    """Every (ours, peer) pair on their common scenes' ``metric`` (:func:`paired`; lower is
    better), with scenes clustered by ``family(scene) -> str`` (default:
    :func:`stereomatch.protocol.family` of the scene's name) and the p-values Holm-corrected over
    all the pairs returned."""
    if family is None:
        from .protocol import family as scene_family

        def family(scene):
            return scene_family(str(scene).rpartition("/")[2])

    per = by_label(records)
    pairs = []
    for o in ours:
        for p in peers:
            if o not in per or p not in per:
                continue
            scenes = [s for s in per[o] if s in per[p]]
            if all(metric in per[x][s] for x in (o, p) for s in scenes):  # records of an older run may lack it
                pairs.append((o, p, scenes))
    data = [([per[o][s][metric] for s in sc], [per[p][s][metric] for s in sc], [family(s) for s in sc])
            for o, p, sc in pairs]  # fmt: skip
    raw = [sign_flip(np.subtract(a, b), fam) for a, b, fam in data]
    adjusted = holm(raw)
    return [dict(ours=o, peer=p, **paired(a, b, clusters=fam, p_adjusted=q))
            for (o, p, _), (a, b, fam), q in zip(pairs, data, adjusted)]  # fmt: skip


def _f(v, fmt=".2f"):
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def results_markdown(split: Mapping, records: Sequence[Mapping], ours: Sequence[str], peers: Sequence[str],
                     notes: Sequence[str] = ()) -> str:  # fmt: skip
    """One split's results: the summary table and the comparisons, with the scenes named."""
    lines = [f"### {split['name']}: {split.get('description', '')}", "",
             f"Tuned on ({len(split['tune'])}): {', '.join(split['tune'])}.", "",
             f"Tested on ({len(split['test'])}): {', '.join(split['test'])}. Every number below is on the test "
             "scenes, which no choice of parameters saw.", "",
             "Means over the test scenes, non-occluded pixels: bad-δ (%) and avgerr, rms, A90 (px) at the working "
             "resolution; full res.: the same errors scaled to the set's full size (bad-2 there is MiddEval3's "
             "headline threshold); density: the method's own estimates before any filling, filled: the share a "
             "refinement step filled (%); time per pair (s), per megapixel and per gigadisparity (s).", "",
             "| method-cost | bad-0.5 | bad-1 | bad-2 | bad-4 | avgerr | rms | A90 | bad-2 full res. | avgerr full "
             "res. | corr | density | filled | s / pair | s / MP | s / GD |",
             "|---|" + "---|" * 16]  # fmt: skip
    cols = ("bad0.5", "bad1", "bad2", "bad4", "avgerr", "rms", "A90", "bad2_full", "avgerr_full")
    for r in summary(records):
        lines.append(f"| {r['label']} | " + " | ".join(_f(r[k]) for k in cols) + f" | {_f(r['corr'], '.3f')} | "
                     f"{_f(r['density'], '.1f')} | {_f(r['filled'], '.1f')} | {_f(r['seconds'], '.3f')} | "
                     f"{_f(r['seconds_per_mp'], '.2f')} | {_f(r['seconds_per_gd'], '.1f')} |")  # fmt: skip
    for metric, name in (("bad2", "bad-2"), ("bad1", "bad-1")):
        comp = comparisons(records, ours, peers, metric=metric)
        if not comp:
            continue
        lines += ["", f"Paired over the test scenes, **{name}**: mean difference (ours minus peer, points; negative = "
                  f"ours better) with its {CONFIDENCE:.0%} cluster-bootstrap interval (scene families resampled), the "
                  "exact sign-flip p over the families and the same p Holm-corrected over this split's comparisons "
                  "of that metric, and per-scene wins / losses.", "",
                  f"| ours | peer | Δ {name} | 95 % interval | families | p | p (Holm) | wins / losses | verdict |",
                  "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for c in comp:
            lines.append(f"| {c['ours']} | {c['peer']} | {c['mean']:+.2f} | [{c['lo']:+.2f}, {c['hi']:+.2f}] | "
                         f"{c['clusters']} | {c['p']:.4f} | {c['p_adj']:.4f} | {c['wins']} / {c['losses']} | "
                         f"{c['verdict']} |")  # fmt: skip
    if peers:
        notes = (*notes, VERDICT_RULE[0].upper() + VERDICT_RULE[1:] + ".")
    lines += [""] + [f"* {n}" for n in notes]
    return "\n".join(lines).rstrip() + "\n"


def forest_plot(splits: Sequence[tuple[str, Sequence[dict]]], path) -> None:
    """The comparisons of each split as a forest plot (one row per ours-vs-peer pair: mean
    difference of bad-2 and its interval; the zero line marks a tie), saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io import atomic_write

    rows = [(name, c) for name, comp in splits for c in comp]
    fig, ax = plt.subplots(figsize=(7.5, 0.32 * len(rows) + 1.2))
    ys = np.arange(len(rows))[::-1]
    colours = {"better": "tab:green", "worse": "tab:red", "tie": "tab:gray"}
    for y, (_, c) in zip(ys, rows):
        ax.plot([c["lo"], c["hi"]], [y, y], color=colours[c["verdict"]], lw=2)
        ax.plot(c["mean"], y, "o", color=colours[c["verdict"]])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(ys, [f"{name}: {c['ours']} vs {c['peer']}" for name, c in rows], fontsize=8)
    ax.set_xlabel(f"Δ bad-2 nonocc, points (ours − peer)\n{CONFIDENCE:.0%} cluster-bootstrap interval over the "
                  "test scene families; grey: tie (corrected sign-flip test)")  # fmt: skip
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)
