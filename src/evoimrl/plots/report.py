"""``evoimrl report RUN_DIR``: one self-contained HTML page of a run (figures embedded)."""

from __future__ import annotations

import base64
import html
import sys
from pathlib import Path

import numpy as np

from evoimrl.evolution.rundir import RunDir
from evoimrl.plots.make import draw_all

CAPTIONS = {
    "floor": "Fig. 1: the floor and one panel per task: its route from start (square) to "
             "target (star), arrows in the direction of travel.",
    "childhood": "Fig. 3a-b: about 300 steps at the start and at the end of childhood; one "
                 "marker per chosen expert, one sample every 5 steps.",
    "childhood_measures": "Whom childhood trains, and where: each expert's share of the "
                          "choices over childhood, P(expert | colour under the retina) in its "
                          "last 10 %, and where the robot spent it.",
    "adult_trials": "Fig. 3c-h: one trial per task at the end of adulthood.",
    "reinforcers": "What each evolved reinforcer rewards: its weights per colour and sampling "
                   "point, and a one-word verdict.",
    "selector": "The selector's choice probabilities along the last trial of the last task.",
    "fitness": "Best and mean fitness per generation.",
}


def _settle_generation(best: np.ndarray, frac: float = 0.95) -> int:
    """First generation whose best fitness reaches ``frac`` of the run's final best."""
    target = frac * best[-1]
    return int(np.argmax(best >= target)) if best[-1] > 0 else len(best) - 1


def build_report(run_dir: Path, out: Path | None = None, quiet: bool = False,
                 formats: tuple[str, ...] = ("png",)) -> Path:
    """Draw the run's figures into its figures folder in ``formats`` (with png, which the
    page embeds) and write the page (default RUN_DIR/report.html)."""
    from evoimrl.plots.figures import reinforcer_verdict

    run_dir = Path(run_dir)
    run = RunDir(run_dir)
    cfg, genome, seed, _ = run.best_replay()
    gens = run.read_generations()
    config_text = run.saved_config()
    fig_dir = run.figures_dir
    draw_all(cfg, genome, seed, fig_dir, [gens], tuple(dict.fromkeys(("png", *formats))),
             quiet)
    from evoimrl.genomes import living_reinforcers

    verdicts = [reinforcer_verdict(w, cfg) for w in living_reinforcers(cfg, genome)[1]]
    best, mean = gens["best"], gens["mean"]
    claims = [
        ("Average and best fitness rise quickly and settle in 10-20 generations",
         f"best reaches 95 % of its final value at generation {_settle_generation(best)}"),
        ("Fitness reaches 0.6-0.8", f"final best {best[-1]:.3f}, final mean {mean[-1]:.3f}"),
        ("Each evolved reinforcer rewards seeing one colour",
         ", ".join(f"expert {k}: {v}" for k, v in enumerate(verdicts))),
    ]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>evoimrl run {html.escape(run_dir.name)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
        "text-align:right}th{background:#f3f3f3}td.l{text-align:left}"
        "img{max-width:100%;border:1px solid #ddd}pre{background:#f7f7f7;padding:1em;"
        "overflow:auto;font-size:12px}</style></head><body>",
        f"<h1>evoimrl run <code>{html.escape(str(run_dir))}</code></h1>",
        f"<p>Preset <b>{html.escape(cfg.preset)}</b>, {cfg.evolution.generations} generations x "
        f"{cfg.evolution.population} individuals, {cfg.experts.n_experts} experts, floor "
        f"<b>{html.escape(cfg.world.floor)}</b>, tasks <b>{html.escape(cfg.world.tasks)}</b>. "
        f"Best genome replayed with lifetime seed {seed}.</p>",
        "<h2>The paper's claims beside this run</h2><table><tr><th>Schembri et al. 2007"
        "</th><th>this run</th></tr>",
        *[f"<tr><td class='l'>{html.escape(a)}</td><td class='l'>{html.escape(b)}</td></tr>"
          for a, b in claims],
        "</table><h2>Figures</h2>",
    ]
    for name, caption in CAPTIONS.items():
        png = fig_dir / f"{name}.png"
        if png.is_file():
            data = base64.b64encode(png.read_bytes()).decode()
            parts.append(f"<figure id='{name}'><img alt='{name}' "
                         f"src='data:image/png;base64,{data}'><figcaption>"
                         f"{html.escape(caption)}</figcaption></figure>")
    parts.append("<h2>Per generation</h2><table><tr><th>generation</th><th>best</th>"
                 "<th>mean</th><th>median</th><th>std</th></tr>")
    for g in range(len(best)):
        parts.append(f"<tr><td>{g}</td><td>{best[g]:.4f}</td><td>{mean[g]:.4f}</td>"
                     f"<td>{gens['median'][g]:.4f}</td><td>{gens['std'][g]:.4f}</td></tr>")
    parts.append("</table><h2>Configuration</h2><pre>"
                 f"{html.escape(config_text)}</pre>")
    # after loading, the page records how many figures decoded (read by the browser test)
    parts.append("<script>window.addEventListener('load',function(){var i=document.images,"
                 "n=0;for(var k=0;k<i.length;k++){if(i[k].complete&&i[k].naturalWidth>0)n++;}"
                 "document.body.setAttribute('data-images-loaded',n+'/'+i.length);});</script>"
                 "</body></html>")
    out = Path(out) if out else run.report_file
    out.write_text("\n".join(parts))
    if not quiet:
        print(f"wrote {out}", file=sys.stderr)
    return out
