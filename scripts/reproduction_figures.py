"""The paper's section 6 figures from sweep folders: mean CA with 95% CI against actions.

Usage: ``python scripts/reproduction_figures.py RUN_FOLDER OUT_FOLDER``. RUN_FOLDER holds
the sweeps of ``scripts/reproduce.sh`` (one folder per sweep, each with ``curves.csv``
and ``report.json``). Writes one PNG per figure into OUT_FOLDER, laid out like the
paper's (one panel per scenario or learner, side by side, all four strategies per
panel): ``fig13.png`` (1B, 2B, 4B with nbc), ``fig14.png`` (4B, 4B4R, 4B8R with nbc),
``fig15.png`` (4B8R with nbc, c45, svm) and ``conflict.png`` (4B4C with nbc and c45).
A panel whose sweep is missing is left out; a figure with no panel is not written.
Prints the files written.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from ermtrace.files import read_csv  # exact floats on every pandas

FIGURES: dict[str, tuple[str, tuple[tuple[str, str], ...]]] = {
    "fig13": (
        "Fig. 13: boxes only (nbc)",
        (("1B-nbc", "(a) 1B"), ("2B-nbc", "(b) 2B"), ("4B-nbc", "(c) 4B")),
    ),
    "fig14": (
        "Fig. 14: four boxes and 0, 4, 8 mobile robots (nbc)",
        (("4B-nbc", "(a) 4B"), ("4B4R-nbc", "(b) 4B4R"), ("4B8R-nbc", "(c) 4B8R")),
    ),
    "fig15": (
        "Fig. 15: 4B8R with three learners",
        (("4B8R-nbc", "(a) nbc"), ("4B8R-c45", "(b) c45"), ("4B8R-svm", "(c) svm")),
    ),
    "conflict": (
        "4B4C: four boxes and four shadow robots (labels contradict the boxes')",
        (("4B4C-nbc", "(a) nbc"), ("4B4C-c45", "(b) c45")),
    ),
}
"""figure file stem -> (title, ((sweep folder name, panel title), ...))"""

STYLE = {
    "NoMerging": ("tab:gray", "o"),
    "MergeAll": ("tab:orange", "s"),
    "Oracle": ("tab:green", "^"),
    "ERM": ("tab:blue", "D"),
}


def draw(run: Path, stem: str, out: Path) -> Path | None:
    """Write one figure; None when none of its sweeps is in `run`."""
    title, panels = FIGURES[stem]
    present = [(name, label) for name, label in panels if (run / name / "curves.csv").is_file()]
    if not present:
        return None
    fig, axes = plt.subplots(
        1, len(present), figsize=(4.6 * len(present), 3.8), sharey=True, squeeze=False
    )
    for ax, (name, label) in zip(axes[0], present, strict=True):
        curves = read_csv(run / name / "curves.csv")
        for strategy, (colour, marker) in STYLE.items():
            c = curves[curves["strategy"] == strategy].sort_values("actions")
            if c.empty:
                continue
            ax.fill_between(
                c["actions"], c["ci_low"], c["ci_high"], color=colour, alpha=0.18, linewidth=0
            )
            ax.plot(
                c["actions"],
                c["ca_mean"],
                color=colour,
                marker=marker,
                markersize=3,
                linewidth=1.2,
                label=strategy,
            )
        reps = int(curves["repetitions"].max()) if "repetitions" in curves else None
        ax.set_title(label + (f" ({reps} runs)" if reps else ""), fontsize=10)
        ax.set_xlabel("actions")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("classification accuracy (mean, 95% CI)")
    axes[0][0].legend(loc="lower right", fontsize=8)
    fig.suptitle(textwrap.fill(title, 45 * len(present)), fontsize=11)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{stem}.png"
    # Fixed metadata, so the same data give the same bytes.
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path


def main(argv: list[str]) -> int:
    """Write every figure that has data."""
    if len(argv) != 2:
        print("usage: reproduction_figures.py RUN_FOLDER OUT_FOLDER", file=sys.stderr)
        return 2
    run, out = Path(argv[0]), Path(argv[1])
    for stem in FIGURES:
        if (path := draw(run, stem, out)) is not None:
            print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
