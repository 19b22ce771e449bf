"""Tables in the docs made from committed study results, never typed in by hand.

A table in a Markdown file sits between two markers::

    <!-- table: childhood-rewards -->
    ...
    <!-- /table -->

``python -m evoimrl.studies.tables`` rewrites every marked table of
README.md, REPRODUCTION.md and docs/*.md from the files under ``results/``; ``--check`` only
reports the tables that differ (the test suite runs it, so the docs cannot drift from the
results).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
MARK = re.compile(r"(<!-- table: ([a-z0-9_-]+) -->\n)(.*?)(<!-- /table -->)", re.S)


def _summary(results: Path) -> dict[tuple[str, str], dict[str, float]]:
    with (results / "summary.csv").open() as f:
        return {(r["condition"], r["metric"]): {k: float(v) if v else math.nan
                                                for k, v in r.items()
                                                if k not in ("condition", "metric")}
                for r in csv.DictReader(f)}


def _tests(results: Path) -> dict[tuple[str, str, str], dict[str, str]]:
    with (results / "tests.csv").open() as f:
        return {(r["a"], r["b"], r["metric"]): r for r in csv.DictReader(f)}


def _cell(s: dict[tuple[str, str], dict[str, float]], cond: str, metric: str,
          fmt: str = ".3f", ci: bool = True) -> str:
    v = s.get((cond, metric))
    if v is None or math.isnan(v["mean"]):
        return "-"
    out = format(v["mean"], fmt)
    if ci and not math.isnan(v["ci_low"]):
        out += f" [{format(v['ci_low'], fmt)}, {format(v['ci_high'], fmt)}]"
    return out


def _vs(test: dict[str, str] | None) -> str:
    """A declared comparison in a cell: difference of the means (Holm p, Cliff's delta)."""
    if test is None:
        return ""
    if not test["mean_a"] or not test["mean_b"] or not test.get("p_holm"):
        return "not measured yet"
    return (f"{float(test['mean_a']) - float(test['mean_b']):+.3f} "
            f"(p {float(test['p_holm']):.2g}, {float(test['cliffs_delta']):+.2f})")


def _stamp(results: Path, root: Path) -> str:
    meta = json.loads((results / "study.json").read_text())
    seeds = meta["seeds"]
    return (f"Study `{meta['name']}`, seeds {seeds[0]}-{seeds[-1]} (n = {len(seeds)} per "
            f"condition), evoimrl {meta['version']} at commit {meta['commit'] or '?'}; "
            f"mean [95 % bootstrap CI]. Files: `{results.relative_to(root)}/`.")


def childhood_rewards(root: Path = ROOT) -> str:
    """Signal x regime: fitness, specialisation, experts skilled, time to skill, largest share
    of childhood, noise share; and the tests against ``none``."""
    results = root / "results" / "childhood_rewards"
    s = _summary(results)
    t = _tests(results)
    regimes = []
    signals = []
    for cond, _ in s:
        r, sig = cond.split("-", 1)
        if r not in regimes:
            regimes.append(r)
        if sig not in signals:
            signals.append(sig)
    lines = [_stamp(results, root), "",
             "| regime | signal | fitness | vs none (Holm p, Cliff's delta) | specialisation | "
             "skilled experts | time to skill (steps) | largest share | noise share |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in regimes:
        for sig in signals:
            cond = f"{r}-{sig}"
            if (cond, "fitness") not in s:
                continue
            vs = _vs(t.get((cond, f"{r}-none", "fitness")))
            lines.append(f"| {r} | {sig} | {_cell(s, cond, 'fitness')} | {vs} | "
                         f"{_cell(s, cond, 'specialisation', '.2f')} | "
                         f"{_cell(s, cond, 'skilled', '.1f', ci=False)} | "
                         f"{_cell(s, cond, 'time_to_skill', ',.0f', ci=False)} | "
                         f"{_cell(s, cond, 'max_share', '.2f', ci=False)} | "
                         f"{_cell(s, cond, 'noise_share', '.3f')} |")
    return "\n".join(lines) + "\n"


def _planned(root: Path, name: str) -> int | None:
    """The runs the study file ``studies/*.toml`` named ``name`` plans (None: no such file)."""
    from evoimrl.studies.spec import load_study

    for path in sorted((root / "studies").glob("*.toml")):
        study = load_study(path)
        if study.name == name:
            return sum(len(study.seeds_of(c)) for c in study.conditions)
    return None


def _stamp_any(results: Path, root: Path) -> str:
    """The study's name, version, commit, runs done (of those planned) and summed wall time
    (any seeds per condition)."""
    meta = json.loads((results / "study.json").read_text())
    with (results / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    wall = sum(float(r["wall_s"]) for r in rows if r.get("wall_s"))
    planned = _planned(root, meta["name"])
    done = (f"all {len(rows)} runs" if planned in (None, len(rows)) else
            f"**{len(rows)} of its {planned} runs so far**")
    return (f"Study `{meta['name']}`, evoimrl {meta['version']} at commit "
            f"{meta['commit'] or '?'}, {done}, {wall / 60:.0f} min of summed run time; mean "
            f"[95 % bootstrap CI] (n). Files: `{results.relative_to(root)}/`.")


def paper_claims_table(root: Path = ROOT) -> str:
    """One row per claim (evoimrl.studies.claims): section, our figure, verdict, command."""
    from evoimrl.studies.claims import paper_claims

    lines = [_stamp_any(root / "results" / "paper", root), "",
             "| claim | section | ours | verdict | command |", "|---|---|---|---|---|"]
    for c in paper_claims(root):
        lines.append(f"| {c.claim} | {c.section} | {c.figure} | **{c.verdict}** | "
                     f"`{c.command}` |")
    return "\n".join(lines) + "\n"


def paper_conditions(root: Path = ROOT) -> str:
    """Per condition of results/paper: kind, scale, fitness (held-out for GA conditions), the
    GA's own numbers, verdicts and the selector's match."""
    from evoimrl.studies.claims import Results

    results = root / "results" / "paper"
    r = Results(results)
    meta = json.loads((results / "study.json").read_text())
    lines = [_stamp_any(results, root), "",
             "| condition | kind | settings | fitness | GA best (final) | GA mean (final) | "
             "random reinforcers, same seeds | one-colour reinforcers | selector match |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, c in meta["conditions"].items():
        own = [x for x in c["set"] if not any(x.startswith(k) for k in (
            "evolution.population", "evolution.parents", "evolution.offspring",
            "lifetime.controller", "lifetime.childhood_steps", "evolution.genome",
            "selector.lr_"))]
        lines.append(f"| {name} | {c['kind']} | {' '.join(f'`{x}`' for x in own)} | "
                     f"{r.cell(name, 'fitness')} | {r.cell(name, 'ga_best')} | "
                     f"{r.cell(name, 'ga_mean')} | {r.cell(name, 'heldout_random')} | "
                     f"{r.cell(name, 'one_colour', '.2f')} | "
                     f"{r.cell(name, 'selector_match', '.2f')} |")
    return "\n".join(lines) + "\n"


def paper_tests(root: Path = ROOT) -> str:
    """Every comparison results/paper declares."""
    return _tests_table(root / "results" / "paper")


def _tests_table(results: Path, metric: bool = False) -> str:
    """Every comparison a study declares (``metric``: with a column naming its metric)."""
    head = "| a | b | " + ("metric | " if metric else "")
    lines = [head + "mean a | mean b | difference | Cliff's delta | Holm p |",
             "|---|---|" + ("---|" if metric else "") + "---|---|---|---|---|"]
    for t in _tests(results).values():
        if metric:
            t = {**t, "b": f"{t['b']} | {t['metric']}"}
        if not t["mean_a"] or not t["mean_b"] or not t.get("p_holm"):
            lines.append(f"| {t['a']} | {t['b']} | - | - | not measured yet | | |")
            continue
        ma, mb = float(t["mean_a"]), float(t["mean_b"])
        lines.append(f"| {t['a']} | {t['b']} | {ma:.3f} | {mb:.3f} | {ma - mb:+.3f} | "
                     f"{float(t['cliffs_delta']):+.2f} | {float(t['p_holm']):.2g} |")
    return "\n".join(lines) + "\n"


def ablation(root: Path = ROOT) -> str:
    """Each deviation of the paper preset put back to its literal value (results/ablation)."""
    results = root / "results" / "ablation"
    s = _summary(results)
    t = _tests(results)
    meta = json.loads((results / "study.json").read_text())
    lines = [_stamp(results, root), "",
             "| condition | fitness | vs paper (Holm p, Cliff's delta) | skilled experts | "
             "specialisation | largest share of childhood |", "|---|---|---|---|---|---|"]
    for name in meta["conditions"]:
        vs = _vs(t.get((name, "paper", "fitness")))
        label = {"paper": "`paper` preset", "literal": "`literal` preset (all ten)"}.get(
            name, f"`{name}` literal")
        lines.append(f"| {label} | {_cell(s, name, 'fitness')} | {vs} | "
                     f"{_cell(s, name, 'skilled', '.1f', ci=False)} | "
                     f"{_cell(s, name, 'specialisation', '.2f', ci=False)} | "
                     f"{_cell(s, name, 'max_share', '.2f', ci=False)} |")
    return "\n".join(lines) + "\n"


def headline(root: Path = ROOT) -> str:
    """Fixed genomes without evolution (results/headline): per condition n, mean [CI], sd,
    median, max, the share of lives at >= 0.6, and the skilled experts."""
    results = root / "results" / "headline"
    s = _summary(results)
    with (results / "runs.csv").open() as f:
        runs = list(csv.DictReader(f))
    meta = json.loads((results / "study.json").read_text())
    lines = [_stamp_any(results, root), "",
             "| condition | n | fitness | sd | median | max | lives >= 0.6 | skilled experts |",
             "|---|---|---|---|---|---|---|---|"]
    for name in meta["conditions"]:
        v = sorted(float(r["fitness"]) for r in runs if r["condition"] == name)
        med = v[len(v) // 2] if len(v) % 2 else (v[len(v) // 2 - 1] + v[len(v) // 2]) / 2
        sd = s[(name, "fitness")]["sd"]
        lines.append(f"| {name} | {len(v)} | {_cell(s, name, 'fitness')} | {sd:.3f} | "
                     f"{med:.3f} | {max(v):.3f} | {sum(x >= 0.6 for x in v)} | "
                     f"{_cell(s, name, 'skilled', '.1f', ci=False)} |")
    return "\n".join(lines) + "\n"


def flat_horizon(root: Path = ROOT) -> str:
    """The learning-only baseline at three discounts (results/flat_horizon), with the
    declared comparisons against the experts' discount."""
    from evoimrl.studies.spec import KIND_SETTINGS

    results = root / "results" / "flat_horizon"
    s = _summary(results)
    t = _tests(results)
    meta = json.loads((results / "study.json").read_text())
    lines = [_stamp_any(results, root), "",
             "| condition | settings | fitness | vs flat_ac (Holm p, Cliff's delta) |",
             "|---|---|---|---|"]
    for name, c in meta["conditions"].items():
        vs = _vs(t.get((name, "flat_ac", "fitness")))
        own = [x for x in c["set"] if x not in KIND_SETTINGS[c["kind"]][1]]
        sets = " ".join(f"`{x}`" for x in own) or "`experts.discount=0.9` (the preset's)"
        lines.append(f"| {name} | {sets} | {_cell(s, name, 'fitness')} | {vs} |")
    return "\n".join(lines) + "\n"


def future_conditions(root: Path = ROOT, study: str = "future") -> str:
    """Beyond the paper (results/future and the other results/future_* studies): per
    condition its settings, fitness (held-out for GA conditions) against its declared
    baseline, the experts that live, the adult choices per trial, the steps in control per
    choice and (fixed genomes: measured in their lifetimes) the childhood measures."""
    results = root / "results" / study
    s = _summary(results)
    t = _tests(results)
    meta = json.loads((results / "study.json").read_text())
    lines = [_stamp_any(results, root), "",
             "| condition | settings | fitness | vs (Holm p, Cliff's delta) | experts living "
             "(best genome) | experts living (final population) | adult choices per trial | "
             "steps per choice (best genome, 1 / beta) | childhood specialisation | skilled "
             "experts |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, c in meta["conditions"].items():
        own = [x for x in c["set"] if not x.startswith(("evolution.population",
                                                        "evolution.generations",
                                                        "evolution.parents",
                                                        "evolution.offspring"))]
        base = next(((a, b) for (a, b, m) in t if a == name and m == "fitness"), None)
        vs = f"vs {base[1]}: {_vs(t[(*base, 'fitness')])}" if base else ""
        lines.append(f"| {name} | {' '.join(f'`{x}`' for x in own)} | "
                     f"{_cell(s, name, 'fitness')} | {vs} | "
                     f"{_cell(s, name, 'n_experts', '.1f')} | "
                     f"{_cell(s, name, 'n_experts_mean', '.1f')} | "
                     f"{_cell(s, name, 'decisions_per_trial', '.1f')} | "
                     f"{_cell(s, name, 'option_steps', '.1f')} | "
                     f"{_cell(s, name, 'specialisation', '.2f')} | "
                     f"{_cell(s, name, 'skilled', '.1f')} |")
    return "\n".join(lines) + "\n"


def hierarchy_use(root: Path = ROOT, study: str = "future_hierarchy") -> str:
    """How the lives of results/future_hierarchy use their children (hierarchy.csv of
    ``python -m evoimrl.studies.hierarchy``): per condition the mean [95 % bootstrap CI] of
    the sub-selectors' share of adult choices and of the routes some expert, and some
    sub-selector, drives alone."""
    from evoimrl.studies.stats import summary

    path = root / "results" / study / "hierarchy.csv"
    with open(path) as f:
        rows = list(csv.DictReader(f))
    lines = [f"{len(rows)} lives, `python -m evoimrl.studies.hierarchy "
             f"studies/{study}.toml results/{study}`. Files: `results/{study}/hierarchy.csv`.",
             "", "| condition | lives | fitness | sub-selectors' share of adult choices | "
             "routes an expert drives alone (of 6) | routes a sub-selector drives alone |",
             "|---|---|---|---|---|---|"]

    def cell(vals: list[str], fmt: str) -> str:
        xs = [float(v) for v in vals if v != ""]
        if not xs:
            return "-"
        m = summary(xs)
        return f"{m['mean']:{fmt}} [{m['ci_low']:{fmt}}, {m['ci_high']:{fmt}}]"

    for name in dict.fromkeys(r["condition"] for r in rows):
        rs = [r for r in rows if r["condition"] == name]
        lines.append(f"| {name} | {len(rs)} | {cell([r['fitness'] for r in rs], '.3f')} | "
                     f"{cell([r['sub_share'] for r in rs], '.2f')} | "
                     f"{cell([r['routes_expert'] for r in rs], '.1f')} | "
                     f"{cell([r['routes_sub'] for r in rs], '.1f')} |")
    return "\n".join(lines) + "\n"


def future_tests(root: Path = ROOT, study: str = "future") -> str:
    """Every comparison results/future (or another study's results) declares, with its
    metric."""
    return _tests_table(root / "results" / study, metric=True)


TABLES: dict[str, Callable[[Path], str]] = {
    "future-conditions": future_conditions, "future-tests": future_tests,
    "future-hidden-conditions": lambda root: future_conditions(root, "future_hidden"),
    "future-hidden-tests": lambda root: future_tests(root, "future_hidden"),
    "future-experts-conditions": lambda root: future_conditions(root, "future_experts"),
    "future-experts-tests": lambda root: future_tests(root, "future_experts"),
    "future-options-conditions": lambda root: future_conditions(root, "future_options"),
    "future-options-tests": lambda root: future_tests(root, "future_options"),
    "future-hierarchy-conditions": lambda root: future_conditions(root, "future_hierarchy"),
    "future-hierarchy-tests": lambda root: future_tests(root, "future_hierarchy"),
    "future-hierarchy-use": hierarchy_use,
    "childhood-rewards": childhood_rewards, "paper-claims": paper_claims_table,
    "paper-conditions": paper_conditions, "paper-tests": paper_tests, "ablation": ablation,
    "headline": headline, "flat-horizon": flat_horizon}
DOCS = ("README.md", "REPRODUCTION.md", "docs/*.md")


def _files(root: Path) -> list[Path]:
    out: list[Path] = []
    for pattern in DOCS:
        out += sorted(root.glob(pattern))
    return out


def regenerate(root: Path = ROOT, check: bool = False) -> list[str]:
    """Rewrite (or, with ``check``, compare) every marked table; returns the stale ones as
    ``file: table``."""
    stale = []
    for path in _files(root):
        text = path.read_text()

        def fill(m: re.Match[str], path: Path = path) -> str:
            name = m.group(2)
            if name not in TABLES:
                raise KeyError(f"{path}: unknown table {name!r}; known: {', '.join(TABLES)}")
            body = TABLES[name](root)
            if body != m.group(3):
                stale.append(f"{path.relative_to(root)}: {name}")
            return m.group(1) + body + m.group(4)

        new = MARK.sub(fill, text)
        if not check and new != text:
            path.write_text(new)
    return stale


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evoimrl.studies.tables",
                                description="Regenerate the docs' marked tables from results/.")
    p.add_argument("--check", action="store_true", help="only report tables that differ")
    args = p.parse_args(argv)
    stale = regenerate(check=args.check)
    for s in stale:
        print(("differs from its results: " if args.check else "rewritten: ") + s,
              file=sys.stderr)
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
