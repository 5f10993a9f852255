"""The plots of a sweep (matplotlib, Agg backend, PNG): moves/oracle against each varied parameter, one line per
drone planner; and the paper's-conditions chart (total moves by guidance condition and person model)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mars.sweep import Spec, finite

#: At most this many panels in one figure (the rest are named in the figure's footnote).
MAX_PANELS = 12


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panel_grid(plt: Any, n: int, *, width_in: float = 4.2, height_in: float = 3.2) -> tuple[Any, list[Any]]:
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width_in * cols, height_in * rows), squeeze=False, sharey=True)
    flat = [ax for row in axes for ax in row]
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _key(row: Mapping[str, Any], names: Sequence[str]) -> tuple[Any, ...]:
    return tuple(row[n] for n in names)


def _finish(plt: Any, fig: Any, path: Path, title: str, skipped: int) -> Path:
    fig.suptitle(title)
    if skipped:
        fig.text(0.01, 0.01, f"{skipped} more panels not drawn (see the table)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_parameter(spec: Spec, rows: Sequence[Mapping[str, Any]], param: str, out: Path) -> Path:
    """``out/moves_vs_PARAM.png``: mean moves/oracle with 95% intervals against ``param``, one line per drone
    planner, one panel per combination of the other varied values, guidance and person model."""
    plt = _pyplot()
    others = [k for k in spec.vary if k != param]
    facet_names = [*others, "guidance", "human"]
    facets = list(itertools.product(*(spec.vary[k] for k in others), spec.guidance, spec.humans))
    shown = facets[:MAX_PANELS]
    fig, axes = _panel_grid(plt, len(shown))
    values = list(spec.vary[param])
    numeric = all(isinstance(v, (int, float)) for v in values)
    xs = values if numeric else list(range(len(values)))
    for ax, facet in zip(axes, shown):
        for planner in spec.planners:
            ys, err = [], []
            for v in values:
                match = [r for r in rows if r["drone_planner"] == planner and r[param] == v
                         and _key(r, facet_names) == facet]
                ys.append(match[0]["mean_moves_over_oracle"] if match else float("nan"))
                err.append(match[0]["moves_over_oracle_ci95"] if match else float("nan"))
            ax.errorbar(xs, ys, yerr=[e if finite(e) else 0.0 for e in err], marker="o", capsize=3, label=planner)
        ax.set_title(", ".join(f"{n}={v}" for n, v in zip(facet_names, facet)), fontsize=9)
        ax.set_xlabel(param)
        ax.set_ylabel("moves / oracle")
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in values])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, title="drone planner", title_fontsize=8)
    episodes = spec.game["episodes"]
    return _finish(plt, fig, out / f"moves_vs_{param}.png",
                   f"moves/oracle against {param} (mean, 95% interval; {episodes} paired maps each)",
                   len(facets) - len(shown))


def plot_conditions(spec: Spec, rows: Sequence[Mapping[str, Any]], out: Path) -> Path:
    """``out/conditions.png``: the paper's chart, mean total moves with 95% intervals by guidance condition
    (groups) and person model (bars), one panel per drone planner, on the first game of the sweep."""
    plt = _pyplot()
    first = next(spec.games())
    game_rows = [r for r in rows if all(r[k] == first[k] for k in spec.vary)]
    shown = list(spec.planners)[:MAX_PANELS]
    fig, axes = _panel_grid(plt, len(shown), width_in=max(4.2, 1.1 * len(spec.guidance) * len(spec.humans)))
    width = 0.8 / len(spec.humans)
    for ax, planner in zip(axes, shown):
        for j, human in enumerate(spec.humans):
            ys, err = [], []
            for g in spec.guidance:
                match = [r for r in game_rows if (r["drone_planner"], r["guidance"], r["human"]) == (planner, g, human)]
                ys.append(match[0]["mean_total_moves"] if match else float("nan"))
                err.append(match[0]["total_moves_ci95"] if match else 0.0)
            ax.bar([i + (j - (len(spec.humans) - 1) / 2) * width for i in range(len(spec.guidance))], ys, width,
                   yerr=[e if finite(e) else 0.0 for e in err], capsize=3, label=human)
        ax.set_xticks(range(len(spec.guidance)), list(spec.guidance))
        ax.set_xlabel("guidance condition")
        ax.set_ylabel("total moves")
        ax.set_title(f"drone planner {planner}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8, title="person model", title_fontsize=8)
    where = ", ".join(f"{k}={first[k]}" for k in spec.vary)
    return _finish(plt, fig, out / "conditions.png",
                   f"total moves by guidance and person model ({where or first['grid']}; mean, 95% interval)",
                   len(spec.planners) - len(shown))


def plot_sweep(spec: Spec, rows: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    """Every plot the sweep calls for: one per varied parameter, and the conditions chart when guidance or the
    person models vary."""
    paths = [plot_parameter(spec, rows, param, out) for param in spec.vary]
    if len(spec.guidance) > 1 or len(spec.humans) > 1:
        paths.append(plot_conditions(spec, rows, out))
    return paths
