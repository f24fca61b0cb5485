"""The report's pictures of the learning: the learned policy beside the paper's Figure 8
(``policy.png``), and the running action as a strip under each wellbeing plot.

A state the robot never tried is drawn hatched grey and labelled "not learned", so the picture
does not pass an untried initial value off as a learned choice.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from dms.learning import NOT_LEARNED, QTable
from dms.params import POSITION_NAMES

ACTION_COLORS = {
    "play_game": "#2ca02c",
    "attract_attention": "#ff7f0e",
    "sleep": "#1f77b4",
    "none": "#f0f0f0",
    NOT_LEARNED: "#d0d0d0",
}
"""One colour per action, shared by the policy picture and the action strips."""


def read_actions(trace: Path) -> dict[str, list[str]]:
    """The running action of every tick of ``trace.csv``, per phase (empty when unreadable)."""
    actions: dict[str, list[str]] = {}
    try:
        with trace.open(newline="", encoding="utf-8") as f:
            for row in csv.DictReader(f):
                actions.setdefault(row["phase"], []).append(row["action"])
    except (OSError, KeyError, csv.Error):
        return {}
    return actions


def draw_action_strip(ax: Any, actions: list[str]) -> None:
    """Colour bands, one per run of equal actions, along minutes (one tick per second)."""
    start = 0
    for i in range(1, len(actions) + 1):
        if i == len(actions) or actions[i] != actions[start]:
            if actions[start] != "none":
                ax.axvspan(start / 60.0, i / 60.0, color=ACTION_COLORS.get(actions[start], "k"), linewidth=0)
            start = i
    ax.set_yticks([])
    ax.set_xlim(0, max(len(actions), 1) / 60.0)
    ax.set_ylabel("action", rotation=0, ha="right", va="center", fontsize=8)


def action_legend(fig: Any) -> None:
    from matplotlib.patches import Patch

    names = ("play_game", "attract_attention", "sleep")
    handles = [Patch(color=ACTION_COLORS[a], label=a.replace("_", " ")) for a in names]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)


def _grid(ax: Any, policy: dict[str, dict[str, str]], title: str) -> None:
    motivations = list(policy)
    for r, m in enumerate(motivations):
        for c, p in enumerate(POSITION_NAMES):
            action = policy[m].get(p, NOT_LEARNED)
            unlearned = action == NOT_LEARNED
            ax.add_patch(_rect(c, len(motivations) - 1 - r, ACTION_COLORS.get(action, "w"), unlearned))
            ax.text(c + 0.5, len(motivations) - 0.5 - r, action.replace("_", "\n"), ha="center", va="center",
                    fontsize=8, style="italic" if unlearned else "normal")  # fmt: skip
    ax.set_xlim(0, len(POSITION_NAMES))
    ax.set_ylim(0, len(motivations))
    ax.set_xticks([c + 0.5 for c in range(len(POSITION_NAMES))], [p.replace("_", " ") for p in POSITION_NAMES],
                  fontsize=8)  # fmt: skip
    ax.set_yticks([len(motivations) - 0.5 - r for r in range(len(motivations))], motivations, fontsize=9)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("user position")


def _rect(x: float, y: float, color: str, hatched: bool) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), 1, 1, facecolor=color, edgecolor="white", linewidth=2, hatch="//" if hatched else None)


def plot_policy(table: QTable, reference: dict[str, dict[str, str]], path: Path, user_id: str = "") -> None:
    """``policy.png``: the learned greedy policy (untried states "not learned") beside ``reference``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 2.8), constrained_layout=True)
    _grid(axes[0], table.learned_policy(), f"learned policy{f' (user {user_id})' if user_id else ''}")
    _grid(axes[1], reference, "the paper's Figure 8")
    fig.savefig(path, dpi=110)
    plt.close(fig)
