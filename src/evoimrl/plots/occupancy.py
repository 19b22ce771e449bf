"""Where childhood is spent, one heat map per condition of a study (e.g. per childhood reward).

    python -m evoimrl.plots.occupancy studies/childhood_rewards.toml --prefix noise_dynamic- \\
        --seed 1 --out results/childhood_rewards/occupancy_noise_dynamic.png

Each ``lifetimes`` condition with a childhood whose name starts with ``--prefix`` lives one
lifetime (the seed given, the condition's genome), traced every 5 childhood steps; a panel
shows the share of childhood the robot's centre spent in each 10 x 10 cm cell, the floor
beneath and the noise region outlined.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from evoimrl.config import ConfigError


def draw_occupancy(study_file: str | Path, prefix: str, seed: int, out: Path) -> Path:
    from evoimrl.lifetime import kernels as K
    from evoimrl.lifetime.run import run_lifetime
    from evoimrl.plots.figures import draw_floor, plt
    from evoimrl.studies.run import condition_genome
    from evoimrl.studies.spec import load_study

    study = load_study(study_file)
    conds = [c for c in study.conditions if c.name.startswith(prefix)
             and c.runner == "lifetimes" and c.config.childhood_steps > 0]
    if not conds:
        raise ConfigError(f"--prefix {prefix!r}: no condition of {study_file} starts with it")
    cols = min(4, len(conds))
    rows = -(-len(conds) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.3 * rows), squeeze=False)
    vmax = 0.0
    maps = []
    for cond in conds:
        cfg = cond.config
        res = run_lifetime(cfg, condition_genome(cond, seed), seed, trace_every=5,
                           measures=False)
        child = res.trace[res.trace[:, K.T_PHASE] == -1]
        size = cfg.world.arena_size
        h, _, _ = np.histogram2d(child[:, K.T_X], child[:, K.T_Y], bins=int(size // 10),
                                 range=[[0, size], [0, size]])
        h /= max(1.0, h.sum())
        vmax = max(vmax, float(h.max()))
        maps.append((cond, res, h))
    for ax, (cond, res, h) in zip(axes.flat, maps, strict=False):
        cfg = cond.config
        size = cfg.world.arena_size
        draw_floor(ax, cfg, alpha=0.3)
        im = ax.imshow(h.T, origin="lower", extent=(0, size, 0, size), cmap="magma_r",
                       alpha=0.8, vmin=0, vmax=vmax)
        if cfg.world.noise_region:
            x0, y0, x1, y1 = cfg.world.noise_region
            ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="black",
                                       lw=1.5, ls="--"))
        ns = res.childhood["noise_share"]
        title = cond.name[len(prefix):] or cond.name
        ax.set_title(title + ("" if ns is None else f"\nnoise share {ns:.3f}"), fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(maps):]:
        ax.axis("off")
    fig.colorbar(im, ax=axes, shrink=0.7, label="share of childhood per 10 x 10 cm")
    fig.suptitle(f"Where childhood is spent ({study.name}, {prefix.rstrip('-')}, seed {seed}; "
                 "dashed: the noise region)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evoimrl.plots.occupancy",
                                description="Occupancy heat maps of childhood, one per "
                                "condition of a study.")
    p.add_argument("study", help="a study file")
    p.add_argument("--prefix", default="", help="conditions whose name starts with this")
    p.add_argument("--seed", type=int, default=1, help="lifetime seed (default 1)")
    p.add_argument("--out", required=True, help="the PNG to write")
    args = p.parse_args(argv)
    try:
        path = draw_occupancy(args.study, args.prefix, args.seed, Path(args.out))
    except ConfigError as e:
        print(f"evoimrl: error: {e}", file=sys.stderr)
        return 2
    print(path, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
