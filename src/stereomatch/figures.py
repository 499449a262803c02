"""The paper's figures (matplotlib/seaborn); functions return figures, callers save them.

* :func:`disparity_grid` — left, right, the six methods' maps and the ground truth for one
  scene and one cost, on one shared colour scale (the paper's Figs 3-5);
* :func:`accuracy_per_image` — corr of every algorithm on every image, one panel per cost
  (the paper's Fig 7);
* :func:`corr_heatmap` — mean corr per method x cost;
* :func:`runtime_vs_accuracy` — seconds against corr, per method and cost.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from .registry import COSTS, METHODS  # noqa: E402

__all__ = [
    "method_colours",
    "cost_colours",
    "disparity_grid",
    "accuracy_per_image",
    "corr_heatmap",
    "runtime_vs_accuracy",
    "left_montage",
    "paper_disparity_figure",
    "correlation_ranges",
    "accuracy_by_category",
]


def disparity_grid(
    left: np.ndarray, right: np.ndarray, maps: Mapping[str, np.ndarray], gt: np.ndarray, title: str
) -> plt.Figure:
    """One row of panels: left, right, each method's disparity, ground truth.

    Parameters
    ----------
    left, right : (H, W) ndarray of float
        Gray views, [0, 255].
    maps : mapping method -> (H, W) ndarray of float
        Disparity maps, pixels (NaN/inf shown as black).
    gt : (H, W) ndarray of float
        Ground truth, inf unknown (black).
    title : str

    Returns
    -------
    Figure; all disparity panels share one colour scale, from the ground truth's known range.
    """
    known = gt[np.isfinite(gt)]
    vmin, vmax = (float(known.min()), float(known.max())) if known.size else (0.0, 1.0)
    panels = [("left", left, "gray", 0, 255), ("right", right, "gray", 0, 255)]
    panels += [(m.upper(), d, "viridis", vmin, vmax) for m, d in maps.items()]
    panels.append(("ground truth", gt, "viridis", vmin, vmax))
    h, w = left.shape
    ncol = min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 3.4 * nrow * h / w + 0.8), squeeze=False)
    cmap_bad = plt.get_cmap("viridis").copy()
    cmap_bad.set_bad("black")
    im = None
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    for ax, (name, img, cmap, lo, hi) in zip(axes.flat, panels):
        data = np.ma.masked_invalid(np.asarray(img, dtype=float))
        shown = ax.imshow(data, cmap=cmap_bad if cmap == "viridis" else cmap, vmin=lo, vmax=hi, interpolation="nearest")
        if cmap == "viridis":
            im = shown
        ax.set_title(name, fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), fraction=0.03, pad=0.02, label="disparity (px)")
    return fig


def _palette(names, cmap: str) -> dict[str, tuple]:
    """name (upper case, as the figures label it) -> a colour of ``cmap``, by registry order."""
    colours = plt.get_cmap(cmap).colors
    return {n.upper(): colours[i % len(colours)] for i, n in enumerate(names)}


def method_colours() -> dict[str, tuple]:
    """The one colour of each registered method in every figure (tab10, then tab20's, by the
    registry's order: the paper's six first), keyed by the upper-case label."""
    return _palette(METHODS, "tab10" if len(METHODS) <= 10 else "tab20")


def cost_colours() -> dict[str, tuple]:
    """The one colour of each registered cost in every figure (Set2, registry order)."""
    return _palette(COSTS, "Set2")


def _ordered(names, present) -> list[str]:
    """``present`` labels (upper case) in the registry's order of ``names``."""
    have = set(present)
    return [n.upper() for n in names if n.upper() in have]


def _image_label(df: pd.DataFrame) -> pd.Series:
    return df["dataset"] + "/" + df["scene"]


def accuracy_per_image(scores: pd.DataFrame, title: str = "Accuracy of every method on every image") -> plt.Figure:
    """corr of every method on every image, one panel per cost (the paper's Fig 7 with the
    paper's methods and costs)."""
    df = scores.assign(image=_image_label(scores), Method=scores["method"].str.upper())
    images = sorted(df["image"].unique())
    costs = [c for c in COSTS if c in set(df["cost"])] or list(COSTS[:1])
    fig, axes = plt.subplots(
        len(costs), 1, figsize=(max(6, 0.6 * len(images) + 3), 2.6 * len(costs)), sharex=True, squeeze=False
    )
    for ax, cost in zip(axes[:, 0], costs):
        sub = df[df["cost"] == cost]
        if len(sub):
            sns.pointplot(
                data=sub,
                x="image",
                y="corr",
                hue="Method",
                order=images,
                hue_order=_ordered(METHODS, sub["Method"]),
                palette=method_colours(),
                ax=ax,
                linestyles="-",
                markersize=4,
                linewidth=1,
            )
        ax.set_title(cost.upper(), fontsize=9)
        ax.set_ylabel("corr with GT")
        ax.set_xlabel("")
        ax.grid(alpha=0.3)
    axes[-1, 0].tick_params(axis="x", rotation=60)
    for lab in axes[-1, 0].get_xticklabels():
        lab.set_horizontalalignment("right")
    fig.suptitle(title, fontsize=10)
    _legend_outside(fig, axes.ravel())
    return fig


def _legend_outside(fig: plt.Figure, axes, title: str | None = None) -> None:
    """One legend for the whole figure, right of the axes (never over the data)."""
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        for hh, ll in zip(h, lab):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    width = fig.get_figwidth()
    right = 1.0 - min(0.35, (0.35 + 0.075 * max((len(x) for x in labels), default=4)) / width) if labels else 1.0
    top = 0.95 if getattr(fig, "_suptitle", None) is not None else 1.0  # room for the title
    fig.tight_layout(rect=(0, 0, right, top))
    if labels:
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(right, 0.5), fontsize=7, frameon=False,
                   title=title, title_fontsize=7)  # fmt: skip


def corr_heatmap(scores: pd.DataFrame) -> plt.Figure:
    """Mean corr per method (rows) x cost (columns)."""
    pivot = scores.pivot_table(index="method", columns="cost", values="corr", aggfunc="mean")
    pivot = pivot.reindex(
        index=[m for m in METHODS if m in pivot.index], columns=[c for c in COSTS if c in pivot.columns]
    )
    pivot.index = [m.upper() for m in pivot.index]
    pivot.columns = [c.upper() for c in pivot.columns]
    fig, ax = plt.subplots(figsize=(4.5, 3.6))
    sns.heatmap(pivot, annot=True, fmt=".3f", cmap="viridis", ax=ax, cbar_kws={"label": "mean corr"})
    ax.set_title("Mean correlation with the ground truth", fontsize=9)
    fig.tight_layout()
    return fig


def runtime_vs_accuracy(scores: pd.DataFrame) -> plt.Figure:
    """Mean seconds (log scale) against mean corr, one marker per method x cost."""
    agg = scores.groupby(["method", "cost"]).agg(corr=("corr", "mean"), seconds=("seconds", "mean")).reset_index()
    agg["Method"] = agg["method"].str.upper()
    agg["Cost"] = agg["cost"].str.upper()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    sns.scatterplot(data=agg, x="seconds", y="corr", hue="Method", style="Cost", s=60, ax=ax,
                    hue_order=_ordered(METHODS, agg["Method"]), style_order=_ordered(COSTS, agg["Cost"]),
                    palette=method_colours())  # fmt: skip
    ax.set_title("Runtime against accuracy (warm runs, compilation excluded)", fontsize=9)
    ax.set_xscale("log")
    # label the decades only: minor labels on a log axis spanning a few decades overlap
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("mean runtime per map (s, log)")
    ax.set_ylabel("mean corr with GT")
    ax.grid(alpha=0.3)
    _legend_outside(fig, [ax])
    return fig


def left_montage(images: list[tuple[str, np.ndarray]], columns: int = 6) -> plt.Figure:
    """The left image of every scene with its name (the paper's Fig. 1).

    Parameters
    ----------
    images : list of (name, (H, W, 3) uint8 RGB or (H, W) gray)
    """
    n = max(1, len(images))
    cols = min(columns, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.0 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (name, img) in zip(axes.flat, images):
        ax.imshow(img, cmap=None if np.ndim(img) == 3 else "gray")
        ax.set_title(name, fontsize=7)
    fig.suptitle("The left image of every scene", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def paper_disparity_figure(scenes: list[dict], cost: str, methods: tuple[str, ...]) -> plt.Figure:
    """The paper's Figs. 3-5: per scene, left RGB, right RGB, BM, BMDP over BP, GF, HOG, DWAC.

    Parameters
    ----------
    scenes : list of dict
        ``name``; ``left``, ``right`` (H, W, 3) uint8 RGB at the working size; ``maps``
        (method -> (H, W) disparity, px); ``corr`` (method -> float); ``gt`` ((H, W), inf
        unknown: its known range is the scene's colour scale).
    cost : str
    methods : tuple of str
        Panel order after the two views (the paper: bm, bmdp, bp, gf, hog, dwac).

    Returns
    -------
    Figure: two panel rows per scene, one shared disparity colour scale and colour bar per
    scene, each map's corr with the ground truth printed under it.
    """
    per_row = 4
    panels = ["left", "right", *methods]
    nrow = -(-len(panels) // per_row)
    h, w = scenes[0]["left"].shape[:2] if scenes else (1, 1)
    fig, axes = plt.subplots(nrow * len(scenes), per_row, squeeze=False,
                             figsize=(3.0 * per_row + 0.8, (3.0 * h / w + 0.45) * nrow * len(scenes)))  # fmt: skip
    # the title just above the first row (fixed inches), not a fraction of a tall figure away;
    # set before the colour bars, which take their room from the axes as they stand
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=1 - 0.5 / height, hspace=0.35, wspace=0.05)
    cmap = plt.get_cmap("jet").copy()
    cmap.set_bad("black")
    for k, sc in enumerate(scenes):
        known = sc["gt"][np.isfinite(sc["gt"])]
        vmin, vmax = (float(known.min()), float(known.max())) if known.size else (0.0, 1.0)
        block = axes[k * nrow : (k + 1) * nrow].ravel()
        im = None
        for ax, name in zip(block, panels):
            ax.set_xticks([])
            ax.set_yticks([])
            if name in ("left", "right"):
                ax.imshow(sc[name])
                ax.set_title(f"{sc['name']} — {name} RGB" if name == "left" else "right RGB", fontsize=8)
                continue
            if name not in sc["maps"]:
                ax.axis("off")
                continue
            im = ax.imshow(np.ma.masked_invalid(sc["maps"][name]), cmap=cmap, vmin=vmin, vmax=vmax)
            ax.set_title(name.upper(), fontsize=8)
            ax.set_xlabel(f"corr {sc['corr'].get(name, float('nan')):.3f}", fontsize=8)
        for ax in block[len(panels) :]:
            ax.axis("off")
        if im is not None:
            fig.colorbar(im, ax=list(block), fraction=0.02, pad=0.01, label="disparity (px)")
    fig.suptitle(f"{cost.upper()}: disparity maps of the six algorithms", fontsize=10, y=1 - 0.12 / height)
    return fig


def correlation_ranges(scores: pd.DataFrame, methods, costs) -> plt.Figure:
    """All algorithms compared by correlation (the paper's Fig. 6): the mean over the images
    with the min-max range, per method, one bar group per cost."""
    df = scores[scores["method"].isin(methods) & scores["cost"].isin(costs)]
    agg = df.groupby(["method", "cost"])["corr"].agg(["mean", "min", "max"])
    fig, ax = plt.subplots(figsize=(1.1 * len(methods) + 2, 3.8))
    width = 0.8 / max(1, len(costs))
    xs = np.arange(len(methods))
    for j, c in enumerate(costs):
        vals = [agg.loc[(m, c)] if (m, c) in agg.index else None for m in methods]
        mean = np.array([v["mean"] if v is not None else np.nan for v in vals])
        lo = np.array([v["mean"] - v["min"] if v is not None else np.nan for v in vals])
        hi = np.array([v["max"] - v["mean"] if v is not None else np.nan for v in vals])
        ax.bar(xs + (j - (len(costs) - 1) / 2) * width, mean, width, yerr=[lo, hi], capsize=2, label=c.upper(),
               color=cost_colours()[c.upper()])  # fmt: skip
    ax.set_xticks(xs, [m.upper() for m in methods])
    ax.set_ylabel("corr with GT (mean, min-max)")
    ax.set_ylim(min(0.0, float(np.nanmin(agg["min"])) - 0.05) if len(agg) else 0.0, 1.0)
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("All algorithms compared by correlation", fontsize=9)
    _legend_outside(fig, [ax], title="cost")
    return fig


def accuracy_by_category(table: pd.DataFrame) -> plt.Figure:
    """Mean corr per texture category (low, medium, high), one panel per cost."""
    costs = [c for c in COSTS if c in set(table["cost"])]  # the registry's order, as everywhere
    fig, axes = plt.subplots(1, max(1, len(costs)), figsize=(3.6 * max(1, len(costs)), 3.2), squeeze=False,
                             sharey=True)  # fmt: skip
    for ax, c in zip(axes[0], costs):
        sub = table[table["cost"] == c].assign(Method=lambda d: d["method"].str.upper())
        sns.barplot(data=sub, x="category", y="mean_corr", hue="Method", order=["low", "medium", "high"], ax=ax,
                    hue_order=_ordered(METHODS, sub["Method"]), palette=method_colours(), saturation=1)  # fmt: skip
        ax.set_title(c.upper(), fontsize=9)
        ax.set_xlabel("texture")
        ax.set_ylabel("mean corr")
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle("Accuracy by texture category", fontsize=10)
    _legend_outside(fig, axes[0])
    return fig
