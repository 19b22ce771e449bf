"""A study directory's figures and its HTML page (``evoimrl report STUDY_DIR``).

Figures, drawn from the study's plain files alone (so a committed ``results/`` directory can
be redrawn without its GA run directories):

- ``fitness_per_generation``: each GA condition's best and mean fitness per generation, the
  mean over its seeds with the 95 % bootstrap CI as a band (``generations.csv``);
- ``final_fitness``: each condition's per-seed fitness (held-out fitness for GA conditions,
  ``runs.csv``) as a strip, with the mean and its 95 % bootstrap CI.
"""

from __future__ import annotations

import base64
import csv
import html
import sys
from pathlib import Path

import numpy as np

from evoimrl.errors import ConfigError
from evoimrl.studies.run import read_study_json
from evoimrl.studies.stats import summary

FIGURES = {
    "fitness_per_generation": "Best (solid) and mean (dashed) fitness per generation as the "
                              "GA saw it (one lifetime per individual), mean over seeds with "
                              "the 95 % bootstrap CI of the mean.",
    "final_fitness": "Fitness per seed: for GA conditions the final best genome's mean over "
                     "the held-out lifetime seeds; for lifetimes conditions one lifetime. "
                     "Bar: mean and 95 % bootstrap CI.",
}


def bootstrap_ci(values: np.ndarray) -> tuple[float, float]:
    """The 95 % bootstrap CI of the mean (:func:`evoimrl.studies.stats.summary`)."""
    s = summary(list(values))
    return s["ci_low"], s["ci_high"]


def _rows(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def check_study_results(study_dir: Path) -> dict:
    """The study's study.json, or ConfigError if ``study_dir`` holds no finished study."""
    study_dir = Path(study_dir)
    meta = read_study_json(study_dir, "STUDY_DIR")
    if not (study_dir / "summary.csv").is_file():
        raise ConfigError(f"STUDY_DIR {study_dir}: no summary.csv yet (the study has not "
                          "finished; continue it with evoimrl study FILE --resume DIR)")
    return meta


def draw_study(study_dir: Path, out_dir: Path, formats: tuple[str, ...] = ("png",)
               ) -> list[Path]:
    """Draw the study's figures into ``out_dir``; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study_dir, out_dir = Path(study_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = check_study_results(study_dir)
    order = list(meta["conditions"])
    written: list[Path] = []

    gens = _rows(study_dir / "generations.csv")
    ga = [c for c in order if any(r["condition"] == c for r in gens)]
    if ga:
        fig, ax = plt.subplots(figsize=(9, 5))
        colours = plt.cm.tab10(np.linspace(0, 1, 10))
        for i, c in enumerate(ga):
            mine = [r for r in gens if r["condition"] == c]
            seeds = sorted({r["seed"] for r in mine})
            n_gen = max(int(r["generation"]) for r in mine)
            for col, style in (("best", "-"), ("mean", "--")):
                table = np.full((len(seeds), n_gen), np.nan)
                for r in mine:
                    table[seeds.index(r["seed"]), int(r["generation"]) - 1] = float(r[col])
                mean = np.nanmean(table, axis=0)
                x = np.arange(1, n_gen + 1)
                ax.plot(x, mean, style, color=colours[i % 10],
                        label=f"{c} (n={len(seeds)})" if col == "best" else None)
                if len(seeds) > 1:
                    lo, hi = zip(*(bootstrap_ci(table[:, g][~np.isnan(table[:, g])])
                                   for g in range(n_gen)), strict=True)
                    ax.fill_between(x, lo, hi, color=colours[i % 10], alpha=0.15, lw=0)
        ax.axhspan(0.6, 0.8, color="0.9", zorder=0, label="the paper's 0.6-0.8")
        ax.set_xlabel("generation")
        ax.set_ylabel("fitness")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=7, ncol=2, loc="lower right")
        ax.set_title(f"{meta['name']}: fitness per generation")
        written += _save(fig, out_dir / "fitness_per_generation", formats)
        plt.close(fig)

    runs = _rows(study_dir / "runs.csv")
    if runs:
        fig, ax = plt.subplots(figsize=(9, 0.45 * len(order) + 1.2))
        rng = np.random.default_rng(0)  # jitter only
        for i, c in enumerate(order):
            vals = np.array([float(r["fitness"]) for r in runs if r["condition"] == c])
            if not len(vals):
                continue
            y = len(order) - 1 - i
            ax.scatter(vals, y + rng.uniform(-0.15, 0.15, len(vals)), s=14, alpha=0.7)
            lo, hi = bootstrap_ci(vals)
            ax.errorbar(vals.mean(), y, xerr=[[vals.mean() - lo], [hi - vals.mean()]],
                        fmt="|", color="k", capsize=4, ms=14)
        ax.set_yticks(range(len(order)))
        ax.set_yticklabels(order[::-1], fontsize=8)
        ax.set_xlim(0, 1)
        ax.set_xlabel("fitness (GA conditions: held-out)")
        ax.set_title(f"{meta['name']}: fitness per seed")
        fig.tight_layout()
        written += _save(fig, out_dir / "final_fitness", formats)
        plt.close(fig)
    return written


def _save(fig, stem: Path, formats: tuple[str, ...]) -> list[Path]:  # type: ignore[no-untyped-def]
    out = []
    for f in formats:
        p = stem.with_suffix(f".{f}")
        fig.savefig(p, dpi=110, bbox_inches="tight")
        out.append(p)
    return out


def _table(rows: list[dict[str, str]], cols: list[str], digits: int = 3) -> str:
    def cell(v: str) -> str:
        try:
            f = float(v)
        except ValueError:
            return f"<td class='l'>{html.escape(v)}</td>"
        return f"<td>{f:.{digits}f}</td>" if not float(f).is_integer() or "." in v else \
            f"<td>{html.escape(v)}</td>"

    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(cell(r.get(c, "")) for c in cols) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def verdict_rows(study_dir: Path) -> list[dict[str, str]]:
    """Per GA condition with evolved reinforcers: runs, the mean fraction of the final best's
    reinforcers that reward one colour, runs whose reinforcers cover all three colours, and
    every run's verdicts."""
    runs = [r for r in _rows(Path(study_dir) / "runs.csv") if r.get("verdicts")]
    out = []
    for c in dict.fromkeys(r["condition"] for r in runs):
        mine = [r for r in runs if r["condition"] == c]
        out.append({"condition": c, "runs": str(len(mine)),
                    "one_colour": f"{np.mean([float(r['one_colour']) for r in mine]):.3f}",
                    "all_three_colours": str(sum(int(r["colours"]) == 3 for r in mine)),
                    "verdicts": "; ".join(r["verdicts"] for r in mine)})
    return out


def build_study_report(study_dir: Path, out: Path | None = None, quiet: bool = False) -> Path:
    """``study_dir/report.html``: summary, comparisons, verdicts and figures on one page."""
    study_dir = Path(study_dir)
    meta = check_study_results(study_dir)
    figs = draw_study(study_dir, study_dir / "figures")
    summary = _rows(study_dir / "summary.csv")
    tests = _rows(study_dir / "tests.csv")
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>evoimrl study {html.escape(meta['name'])}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;margin-bottom:1em}td,th{border:1px solid #ccc;"
        "padding:3px 8px;text-align:right;font-size:13px}th{background:#f3f3f3}"
        "td.l{text-align:left}img{max-width:100%;border:1px solid #ddd}</style></head><body>",
        f"<h1>evoimrl study <code>{html.escape(meta['name'])}</code></h1>",
        f"<p>Preset <b>{html.escape(meta['preset'])}</b>, seeds {meta['seeds']}, evoimrl "
        f"{html.escape(str(meta.get('version')))} (commit "
        f"{html.escape(str(meta.get('commit') or 'unknown'))}); directory "
        f"<code>{html.escape(str(study_dir))}</code>.</p>",
        "<h2>Per condition</h2>",
        _table([r for r in summary if r["metric"] in ("fitness", "ga_best", "heldout_top",
                                                      "heldout_random", "selector_match",
                                                      "specialisation")],
               ["condition", "metric", "n", "mean", "sd", "ci_low", "ci_high"]),
        "<h2>Comparisons</h2><p>Mann-Whitney U, Cliff's delta, Holm-corrected p.</p>",
        _table(tests, [c for c in ("a", "b", "metric", "n_a", "n_b", "mean_a", "mean_b",
                                   "delta", "p", "p_holm") if not tests or c in tests[0]]),
    ]
    verdicts = verdict_rows(study_dir)
    if verdicts:
        parts += ["<h2>Reinforcer verdicts</h2><p>What each final best genome's reinforcers "
                  "reward (docs/model.md#reinforcer-verdicts).</p>",
                  _table(verdicts, ["condition", "runs", "one_colour", "all_three_colours",
                                    "verdicts"])]
    parts.append("<h2>Figures</h2>")
    for p in figs:
        data = base64.b64encode(p.read_bytes()).decode()
        parts.append(f"<figure id='{p.stem}'><img alt='{p.stem}' src='data:image/png;base64,"
                     f"{data}'><figcaption>{html.escape(FIGURES[p.stem])}</figcaption>"
                     "</figure>")
    parts.append("<h2>Conditions</h2>")
    parts.append(_table([{"condition": k, "kind": v["kind"], "set": " ".join(v["set"]),
                          "config_hash": v["config_hash"]}
                         for k, v in meta["conditions"].items()],
                        ["condition", "kind", "set", "config_hash"]))
    parts.append("</body></html>")
    out = Path(out) if out else study_dir / "report.html"
    out.write_text("\n".join(parts))
    if not quiet:
        print(f"wrote {out}", file=sys.stderr)
    return out
