"""The paper's figures (Fig. 1, Fig. 3) and a run's numbers, drawn with matplotlib.

One palette throughout: the trail colours of the floor, and one marker (and shade) per expert.
Distances are in centimetres. Every ``fig_*`` function returns a matplotlib Figure; the caller
saves it (see :func:`save`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evoimrl.config import Config  # noqa: E402
from evoimrl.lifetime import kernels as K  # noqa: E402
from evoimrl.lifetime.run import LifetimeResult, child_names  # noqa: E402
from evoimrl.world.floor import COLOUR_NAMES, Floor  # noqa: E402
from evoimrl.world.world import build_world  # noqa: E402

TRAIL = {"red": "#d62728", "green": "#2ca02c", "blue": "#1f77b4"}
TRAIL_RGB = np.array([[214, 39, 40], [44, 160, 44], [31, 119, 180]], dtype=np.uint8)
BARE_RGB = np.array([245, 245, 240], dtype=np.uint8)
EXPERT_MARKERS = ["s", "o", "x", "^", "D", "v", "P", "*"]
EXPERT_COLOURS = ["#000000", "#7f3fbf", "#e08000", "#008080", "#bf3f7f", "#606060", "#3f7fbf",
                  "#7f7f00"]


def expert_style(k: int, label: str | None = None) -> dict[str, Any]:
    """The marker of the selector's child k (``label``: its name, default ``expert k``)."""
    m = EXPERT_MARKERS[k % len(EXPERT_MARKERS)]
    c = EXPERT_COLOURS[k % len(EXPERT_COLOURS)]
    label = label or f"expert {k}"
    if m in ("o", "^", "D", "v"):  # hollow
        return {"marker": m, "facecolors": "none", "edgecolors": c, "label": label}
    return {"marker": m, "color": c, "label": label}


def floor_image(floor: Floor) -> np.ndarray:
    """The floor as an RGB image at 1 pixel per cm (row 0 = y 0)."""
    k = max(1, int(round(1.0 / floor.resolution)))
    r = floor.raster[::k, ::k]
    img = np.broadcast_to(BARE_RGB, r.shape + (3,)).copy()
    for c in range(3):
        img[(r >> c) & 1 == 1] = TRAIL_RGB[c]
    return img


def draw_floor(ax, cfg: Config, alpha: float = 1.0) -> None:
    """The floor texture, in cm, without tasks (see :func:`draw_route`)."""
    world = build_world(cfg.world, cfg.robot)
    size = world.floor.size
    ax.imshow(floor_image(world.floor), origin="lower", extent=(0, size, 0, size), alpha=alpha,
              interpolation="nearest")
    ax.set_xlim(0, size)
    ax.set_ylim(0, size)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")


START_STYLE = {"marker": "H", "color": "white", "mec": "black", "mew": 2, "ms": 11, "ls": "none"}
TARGET_STYLE = {"marker": "*", "color": "#ffd000", "mec": "black", "ms": 15, "ls": "none"}


def draw_route(ax, task, colour: str = "black") -> None:
    """A task's route (its zigzag of edges from start to target), an arrow on each edge in the
    direction of travel, the start (square) and the target (star)."""
    pts = task.waypoints
    ax.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=2.5, alpha=0.9, solid_capstyle="round")
    for p, q in zip(pts[:-1], pts[1:], strict=True):
        mid = p + 0.55 * (q - p)
        ax.annotate("", xy=mid, xytext=p + 0.35 * (q - p),
                    arrowprops={"arrowstyle": "-|>", "lw": 2, "color": colour,
                                "mutation_scale": 16})
    ax.plot(*task.start, **START_STYLE)
    ax.plot(*task.target, **TARGET_STYLE)


def marker_legend_handles(target_radius: float) -> list:
    from matplotlib.lines import Line2D

    return [Line2D([], [], label="start (initial heading along the first edge)", **START_STYLE),
            Line2D([], [], label=f"target (success within {target_radius:g} cm)",
                   **TARGET_STYLE),
            Line2D([], [], color="black", lw=2.5, marker=">", label="route, in the direction "
                   "of travel")]


def fig_floor(cfg: Config):
    """Fig. 1: the floor and one panel per task: its route from start to target (opposite
    tasks share their trails, so they get panels of their own)."""
    tasks = build_world(cfg.world, cfg.robot).tasks
    cols = min(3, len(tasks))
    rows_n = math.ceil(len(tasks) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(3.6 * cols, 3.6 * rows_n + 0.8),
                             squeeze=False, layout="constrained")
    for i, t in enumerate(tasks):
        ax = axes[i // cols][i % cols]
        draw_floor(ax, cfg, alpha=0.6)
        draw_route(ax, t)
        ax.set_title(f"{t.name}: {len(t.route)} edges, {t.distance:.0f} cm", fontsize=10)
        if i % cols:
            ax.set_ylabel("")
        if i // cols < rows_n - 1:
            ax.set_xlabel("")
    for j in range(len(tasks), rows_n * cols):
        axes[j // cols][j % cols].axis("off")
    fig.legend(handles=marker_legend_handles(cfg.world.target_radius), loc="outside lower center",
               ncol=3, fontsize=8)
    fig.suptitle(f"Floor '{cfg.world.floor}' and tasks '{cfg.world.tasks}'")
    return fig


def expert_legend_handles(n_experts: int, names: list[str] | None = None) -> list:
    from matplotlib.lines import Line2D

    out = []
    for k in range(n_experts):
        st = expert_style(k, names[k] if names else None)
        kw = {"mfc": "none", "mec": st["edgecolors"]} if "edgecolors" in st else \
            {"color": st["color"]}
        out.append(Line2D([], [], marker=st["marker"], ls="none", label=st["label"], **kw))
    return out


def _draw_path(ax, rows: np.ndarray, n_experts: int, robot_radius: float | None = None) -> None:
    ax.plot(rows[:, K.T_X], rows[:, K.T_Y], "-", color="0.4", lw=0.6)
    for k in range(n_experts):
        sel = rows[:, K.T_EXPERT] == k
        if sel.any():
            ax.scatter(rows[sel, K.T_X], rows[sel, K.T_Y], s=14, linewidths=0.9,
                       **expert_style(k))
    if robot_radius and len(rows):
        x, y, h = rows[-1, K.T_X], rows[-1, K.T_Y], rows[-1, K.T_HEADING]
        ax.add_patch(plt.Circle((x, y), robot_radius, fill=False, color="black", lw=1))
        c, s = math.cos(h), math.sin(h)
        corners = [(15, 12), (23, 12), (23, -12), (15, -12), (15, 12)]
        ax.plot([x + a * c - b * s for a, b in corners], [y + a * s + b * c for a, b in corners],
                "-", color="black", lw=1)


def childhood_windows(result: LifetimeResult, steps: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Trace rows of the first and the last ``steps`` steps of childhood."""
    tr = result.trace
    child = tr[tr[:, K.T_PHASE] == -1]
    first = child[child[:, K.T_STEP] < steps]
    last = child[child[:, K.T_STEP] >= child[-1, K.T_STEP] - steps] if len(child) else child
    return first, last


def fig_childhood(cfg: Config, result: LifetimeResult, steps: int = 300):
    """Fig. 3a-b: about ``steps`` steps at the start and at the end of childhood."""
    first, last = childhood_windows(result, steps)
    names = child_names(cfg)  # the experts, then any sub-selectors
    fig, axes = plt.subplots(1, 2, figsize=(11, 6.2), layout="constrained")
    for ax, rows, title in ((axes[0], first, "start of childhood"),
                            (axes[1], last, "end of childhood")):
        draw_floor(ax, cfg, alpha=0.55)
        _draw_path(ax, rows, len(names), cfg.robot.diameter / 2)
        ax.set_title(f"{title} ({len(rows)} samples)")
    fig.legend(handles=expert_legend_handles(len(names), names), loc="outside lower center",
               ncol=min(8, len(names)), fontsize=8,
               title="chosen expert (one sample every 5 steps)", title_fontsize=8)
    return fig


def last_trial(result: LifetimeResult, task: int, max_speed: float = 2.0) -> np.ndarray:
    """Trace rows of the last complete trial (start to target) of a task; if the robot never
    succeeded, its last 100 samples. Column ``T_SUCCESS`` counts the successes before each
    step, so the rows where it equals c run from success c to success c + 1; a return to the
    start without success (``lifetime.adult_timeout``) shows as a jump of the position, and
    the trial is the part after the last such jump."""
    tr = result.trace
    rows = tr[tr[:, K.T_PHASE] == task]
    if len(rows) == 0:
        return rows
    running = rows[-1, K.T_SUCCESS]
    if running == 0:
        return rows[-100:]
    trial = rows[rows[:, K.T_SUCCESS] == running - 1]
    if len(trial) > 1:
        every = float(trial[1, K.T_STEP] - trial[0, K.T_STEP])
        step = np.hypot(np.diff(trial[:, K.T_X]), np.diff(trial[:, K.T_Y]))
        jumps = np.flatnonzero(step > every * max_speed + 1e-6)
        if len(jumps):
            trial = trial[jumps[-1] + 1:]
    return trial


def fig_adult_trials(cfg: Config, result: LifetimeResult):
    """Fig. 3c-h: one trial per task at the end of adulthood, markers per chosen expert."""
    tasks = build_world(cfg.world, cfg.robot).tasks
    names = child_names(cfg)  # the experts, then any sub-selectors
    cols = 3
    rows_n = math.ceil(len(tasks) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 4.2 * rows_n + 0.8),
                             squeeze=False, layout="constrained")
    for i, t in enumerate(tasks):
        ax = axes[i // cols][i % cols]
        draw_floor(ax, cfg, alpha=0.55)
        trial = last_trial(result, i, cfg.robot.max_speed)
        _draw_path(ax, trial, len(names))
        ax.plot(*t.start, **START_STYLE)
        ax.plot(*t.target, **TARGET_STYLE)
        ax.set_title(f"{t.name}: {int(result.successes[i])}/{int(result.max_successes[i])} "
                     f"successes", fontsize=10)
    for j in range(len(tasks), rows_n * cols):
        axes[j // cols][j % cols].axis("off")
    fig.legend(handles=[*expert_legend_handles(len(names), names),
                        *marker_legend_handles(cfg.world.target_radius)[:2]],
               loc="outside lower center", ncol=min(5, len(names) + 2), fontsize=8)
    return fig


def fig_fitness(tables: list[dict[str, np.ndarray]], labels: list[str] | None = None):
    """Best and mean fitness per generation; with several runs, their mean and min-max band."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    gens = min(len(t["best"]) for t in tables)
    x = np.arange(gens)
    best = np.array([t["best"][:gens] for t in tables])
    mean = np.array([t["mean"][:gens] for t in tables])
    if len(tables) == 1:
        ax.plot(x, best[0], "-o", ms=3, color="black", label="best")
        ax.plot(x, mean[0], "-", color="0.5", label="mean")
    else:
        for arr, name, col in ((best, "best", "black"), (mean, "mean", "0.5")):
            ax.plot(x, arr.mean(0), "-", color=col, label=f"{name} (mean of {len(tables)} runs)")
            ax.fill_between(x, arr.min(0), arr.max(0), color=col, alpha=0.2)
    ax.axhspan(0.6, 0.8, color="#2ca02c", alpha=0.08, label="paper: 0.6-0.8")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("Fitness per generation")
    return fig


def reinforcer_verdict(w: np.ndarray, cfg: Config | None = None) -> str:
    """What a reinforcer rewards (:func:`evoimrl.learners.reinforcer.reinforcer_verdict`,
    with the patterns of ``cfg``'s retina and trail width; the paper preset's by default)."""
    from evoimrl.config import load_config
    from evoimrl.learners.reinforcer import colour_patterns
    from evoimrl.learners.reinforcer import reinforcer_verdict as verdict

    cfg = cfg or load_config("paper")
    return verdict(w, colour_patterns(cfg.robot.retina_rows, cfg.robot.retina_columns,
                                      cfg.world.trail_width))


def fig_reinforcers(cfg: Config, genome: np.ndarray):
    """What each reinforcer rewards: its weights as a 2 x 6 map per colour, and a verdict
    (the experts that live; their genes left out: :func:`evoimrl.genomes.living_reinforcers`)."""
    from evoimrl.genomes import living_reinforcers

    names, genome = living_reinforcers(cfg, genome)
    n = genome.shape[0]
    rows, cols = len(cfg.robot.retina_rows), len(cfg.robot.retina_columns)
    # a 2 x 6 map is 3 times wider than tall: rows of ~1.2 in leave no empty band between them
    fig, axes = plt.subplots(n, 3, figsize=(10, 1.05 * n + 0.9), squeeze=False,
                             layout="constrained")
    lim = float(np.abs(genome[:, :-1]).max()) or 1.0
    for k in range(n):
        for c in range(3):
            ax = axes[k][c]
            m = genome[k, c:-1:3].reshape(rows, cols)[::-1]  # far row on top
            im = ax.imshow(m, cmap="RdBu_r", vmin=-lim, vmax=lim)
            ax.set_xticks(range(cols), [f"{v:+.0f}" for v in cfg.robot.retina_columns],
                          fontsize=7)
            ax.set_yticks(range(rows), [f"{v:.0f}" for v in cfg.robot.retina_rows[::-1]],
                          fontsize=7)
            if k == 0:
                ax.set_title(COLOUR_NAMES[c], color=TRAIL[COLOUR_NAMES[c]])
            if c == 0:
                ax.set_ylabel(f"expert {names[k]}: '{reinforcer_verdict(genome[k], cfg)}'\n"
                              f"bias {genome[k, -1]:+.2f}\nahead (cm)", fontsize=8)
            if k == n - 1:
                ax.set_xlabel("lateral (cm, + = left)", fontsize=7)
    fig.colorbar(im, ax=axes, shrink=0.8, label="weight")
    fig.suptitle("Reinforcer weights (receptor of each colour at each sampling point)")
    return fig


def save(fig, out_dir: Path, name: str, formats: tuple[str, ...] = ("png", "svg")) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        p = out_dir / f"{name}.{fmt}"
        fig.savefig(p, dpi=120, bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return paths


def fig_selector(cfg: Config, result: LifetimeResult):
    """The selector's choice probabilities along the last trial of the last task: the
    probabilities of the final selector (the weights at the end of adulthood), recomputed on
    the retina at each sampled pose, with the expert chosen at that step."""
    from evoimrl.learners.selector import HiddenSelector, choice_probabilities, policy_outputs
    from evoimrl.world.robot import read_retina

    world = build_world(cfg.world, cfg.robot)
    ti = len(world.tasks) - 1
    trial = last_trial(result, ti, cfg.robot.max_speed)
    policy = cfg.selector.policy
    if result.selector_layers is not None:  # selector.hidden > 0
        net = HiddenSelector(**result.selector_layers)

        def probabilities(x):
            return policy_outputs(net.logits(x), policy)[1]
    else:
        def probabilities(x):
            return choice_probabilities(result.selector, x, policy)[1]
    probs = np.array([probabilities(read_retina(world.floor, cfg.robot, r[K.T_X], r[K.T_Y],
                                                r[K.T_HEADING])) for r in trial])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5),
                                  gridspec_kw={"width_ratios": [1.6, 1]})
    steps = trial[:, K.T_STEP] - (trial[0, K.T_STEP] if len(trial) else 0)
    names = child_names(cfg)  # the experts, then any sub-selectors
    for k, name in enumerate(names):
        col = EXPERT_COLOURS[k % len(EXPERT_COLOURS)]
        if len(trial):
            ax.plot(steps, probs[:, k], "-", color=col, label=f"P({name})")
            chosen = trial[:, K.T_EXPERT] == k
            ax.scatter(steps[chosen], np.full(chosen.sum(), 1.04 + 0.03 * k), s=10,
                       **{**expert_style(k), "label": None})
    ax.set_ylim(0, 1.04 + 0.03 * len(names) + 0.03)
    ax.set_xlabel("step of the trial")
    ax.set_ylabel("choice probability")
    ax.set_title(f"{world.tasks[ti].name}, last trial: final selector's probabilities "
                 "(markers: expert chosen)", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    draw_floor(ax2, cfg, alpha=0.55)
    _draw_path(ax2, trial, len(names))
    ax2.plot(*world.tasks[ti].start, **START_STYLE)
    ax2.plot(*world.tasks[ti].target, **TARGET_STYLE)
    ax2.legend(handles=[*expert_legend_handles(len(names), names),
                        *marker_legend_handles(cfg.world.target_radius)[:2]], fontsize=6,
               loc="upper right")
    ax2.set_title("the trial: chosen expert at each sample", fontsize=9)
    return fig


def fig_childhood_measures(cfg: Config, result: LifetimeResult):
    """Whom childhood trains, and where (docs of :mod:`evoimrl.lifetime.childhood`): each
    expert's share of the choices over childhood, P(expert | colour under the retina) in the
    last 10 %, and where the robot spent childhood (from the trace), the noise region
    outlined."""
    ch = result.childhood
    names = child_names(cfg)  # the experts, then any sub-selectors
    n = len(names)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), gridspec_kw={"width_ratios": [1.4, 0.8,
                                                                                      1]})
    ax = axes[0]
    share = np.array([[np.nan if v is None else v for v in row] for row in ch["share"]])
    x = (np.arange(share.shape[1]) + 0.5) * cfg.lifetime.curve_bin
    tts = ch.get("time_to_skill") or [None] * n
    for k in range(n):
        label = names[k] + ("" if tts[k] is None else f" (skilled at {tts[k]:,})")
        ax.plot(x, share[k], color=EXPERT_COLOURS[k % len(EXPERT_COLOURS)], label=label)
    ax.axhline(1 / n, color="grey", lw=0.8, ls=":", label="uniform")
    ax.set_xlabel("childhood step")
    ax.set_ylabel("share of the choices")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"Choices ({cfg.selector.child_reward})")
    ax = axes[1]
    a = np.array([[np.nan if v is None else v for v in row] for row in ch["assignment"]])
    ax.imshow(a, cmap="Greys", vmin=0, vmax=1, aspect="auto")
    for k in range(n):
        for c in range(3):
            if not np.isnan(a[k, c]):
                ax.text(c, k, f"{a[k, c]:.2f}", ha="center", va="center", fontsize=8,
                        color="white" if a[k, c] > 0.5 else "black")
    ax.set_xticks(range(3), COLOUR_NAMES)
    ax.set_yticks(range(n), names)
    ax.set_title(f"P(expert | colour), last 10 %\nspecialisation {ch['specialisation']:.2f}",
                 fontsize=9)
    ax = axes[2]
    draw_floor(ax, cfg, alpha=0.35)
    if result.trace is not None:
        rows = result.trace[result.trace[:, K.T_PHASE] == -1]
        size = cfg.world.arena_size
        h, xe, ye = np.histogram2d(rows[:, K.T_X], rows[:, K.T_Y], bins=24,
                                   range=[[0, size], [0, size]])
        ax.imshow(h.T / max(1.0, h.sum()), origin="lower", extent=(0, size, 0, size),
                  cmap="magma_r", alpha=0.75)
    if cfg.world.noise_region:
        x0, y0, x1, y1 = cfg.world.noise_region
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="black",
                                   lw=1.5, ls="--", label="noise region"))
        ax.legend(fontsize=7, loc="upper right")
    title = "Where childhood is spent"
    if ch["noise_share"] is not None:
        title += f"\nnoise share {ch['noise_share']:.2f}"
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
