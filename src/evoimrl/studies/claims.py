"""The paper's claims checked against committed study results, each with a stated rule.

Every claim names its section of Schembri, Mirolli & Baldassarre (ICDL 2007) (or of the
comparisons its Discussion cites), the study files its evidence comes from, our figure, and
a verdict by the rule written beside it (``reproduced``, ``partly``, ``not reproduced``), so
that REPRODUCTION.md is regenerated from ``results/`` by ``python -m evoimrl.studies.tables``
and never typed in by hand.

Rules (``a > b`` means: the Holm-corrected two-sided Mann-Whitney p of the study's declared
comparison is below ALPHA and a's mean is the larger):

- fitness within 10-20 generations: ``reproduced`` when every full-scale run's GA mean
  reached 0.6 by generation 20 and the final held-out fitness is at least 0.6; ``partly``
  when the mean [CI] of the held-out fitness reaches 0.6 but some run was late;
- one colour per reinforcer / per expert: ``reproduced`` at >= 0.9 of them, ``partly`` at
  >= 0.5;
- the selector uses the trail's expert and switches at junctions: ``reproduced`` when the mean
  on-trail match is >= 0.8 and so is the mean switching at crossings (when measured:
  ``junctions.csv``), ``partly`` when the CI of either lies above chance (1 / experts), else
  ``not reproduced``;
- "beats": ``reproduced`` when a > b, ``not reproduced`` when b > a or when no difference is
  detected (the mean difference is given);
- robustness (experts, floors): ``reproduced`` when every condition's mean held-out fitness
  is >= 0.6, ``partly`` when some are;
- surprise steers childhood: ``reproduced`` when surprise both specialises childhood and
  improves fitness over no intrinsic reward (a > b on each), ``partly`` when only one holds;
- the noisy region is avoided: ``reproduced`` when surprise's share of childhood in the
  noisy region is below both no intrinsic reward's there and its own share of the same
  rectangle without noise, with disjoint 95 % CIs; ``partly`` when only the first holds.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ALPHA = 0.05
NOT_YET = "not measured yet"  # the study has not reached these runs


@dataclass(frozen=True)
class Claim:
    claim: str
    section: str
    figure: str  # ours: mean [95 % CI] (n)
    verdict: str
    command: str


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


class Results:
    """One study directory's runs, summary and tests."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.runs = _rows(path / "runs.csv")
        self.summary = {(r["condition"], r["metric"]): r for r in _rows(path / "summary.csv")}
        self.tests = {(r["a"], r["b"], r["metric"]): r for r in _rows(path / "tests.csv")}

    def values(self, cond: str, col: str) -> list[float]:
        return [float(r[col]) for r in self.runs if r["condition"] == cond and r.get(col)]

    def has(self, cond: str) -> bool:
        return any(r["condition"] == cond for r in self.runs)

    def cell(self, cond: str, metric: str, fmt: str = ".3f") -> str:
        s = self.summary.get((cond, metric))
        if s is None or not s["mean"]:
            return "-"
        out = format(float(s["mean"]), fmt)
        if s["ci_low"] and int(s["n"]) > 1:
            out += f" [{format(float(s['ci_low']), fmt)}, {format(float(s['ci_high']), fmt)}]"
        return f"{out} (n = {s['n']})"

    def mean(self, cond: str, metric: str) -> float:
        s = self.summary.get((cond, metric))
        return float(s["mean"]) if s and s["mean"] else math.nan

    def ci(self, cond: str, metric: str) -> tuple[float, float]:
        s = self.summary.get((cond, metric))
        if s is None or not s["ci_low"]:
            return math.nan, math.nan
        return float(s["ci_low"]), float(s["ci_high"])

    def junctions(self, cond: str) -> dict[str, float | int | str] | None:
        """The runs' junction switching (``junctions.csv`` of
        :mod:`evoimrl.studies.junctions`): mean, CI, its cell, the crossings; None without
        the file or its rows."""
        from evoimrl.studies.stats import summary

        path = self.path / "junctions.csv"
        if not path.is_file():
            return None
        rows = [r for r in _rows(path) if r["condition"] == cond]
        s = summary([float(r["switched"]) for r in rows if r["switched"]])
        if not s["n"]:
            return None
        cell = f"{s['mean']:.3f}"
        if s["n"] > 1:
            cell += f" [{s['ci_low']:.3f}, {s['ci_high']:.3f}]"
        return {"mean": s["mean"], "ci_low": s["ci_low"], "cell": f"{cell} (n = {s['n']})",
                "crossings": sum(int(r["crossings"]) for r in rows)}

    def beats(self, a: str, b: str, metric: str = "fitness") -> tuple[str, str]:
        """(verdict, words) of the declared comparison a vs b."""
        t = self.tests.get((a, b, metric))
        if t is None:
            raise KeyError(f"{self.path}/tests.csv: no comparison {a} vs {b} ({metric})")
        if not t["mean_a"] or not t["mean_b"] or not t.get("p_holm"):
            return NOT_YET, f"{a} vs {b}: not measured yet (n = {t['n_a']}, {t['n_b']})"
        ma, mb, p = float(t["mean_a"]), float(t["mean_b"]), float(t["p_holm"])
        words = (f"{a} {ma:.3f} vs {b} {mb:.3f} ({ma - mb:+.3f}, Holm p {p:.2g}, "
                 f"Cliff's delta {float(t['cliffs_delta']):+.2f}; n = {t['n_a']}, {t['n_b']})")
        if p < ALPHA:
            return ("reproduced" if ma > mb else "not reproduced"), words
        return "not reproduced", words + ": no difference detected"


def _grade(x: float, full: float, part: float) -> str:
    if math.isnan(x):
        return NOT_YET
    return "reproduced" if x >= full else "partly" if x >= part else "not reproduced"


def paper_claims(root: Path) -> list[Claim]:
    """The claims of REPRODUCTION.md from results/paper and results/childhood_rewards."""
    p = Results(root / "results" / "paper")
    cr = Results(root / "results" / "childhood_rewards")
    cmd = "evoimrl study studies/paper.toml --out results/paper"
    out = []

    first = p.values("evolve", "first_gen_mean")
    n_runs = len(p.values("evolve", "fitness"))
    late = n_runs - sum(1 for v in first if v <= 20)
    held_lo = p.ci("evolve", "fitness")[0]
    v = (NOT_YET if not n_runs else
         "reproduced" if late == 0 and held_lo >= 0.6 else
         "partly" if p.mean("evolve", "fitness") >= 0.6 else "not reproduced")
    out.append(Claim(
        "Average and best fitness rise quickly and settle in 10-20 generations, at 0.6-0.8",
        "IV, Fig. 2",
        f"GA best at generation 50 {p.cell('evolve', 'ga_best')}, GA mean "
        f"{p.cell('evolve', 'ga_mean')}; first generation with mean >= 0.6: "
        f"{', '.join(str(int(x)) for x in first) or 'never'} "
        f"({n_runs - len(first)} runs never); held-out fitness of the final best "
        f"{p.cell('evolve', 'fitness')}"
        + (" (above the paper's band)" if p.mean("evolve", "ga_mean") > 0.8 else ""), v, cmd))

    one = p.mean("evolve", "one_colour")
    all3 = sum(1 for x in p.values("evolve", "colours") if x == 3)
    out.append(Claim(
        "Each evolved reinforcer rewards seeing one colour", "IV",
        f"fraction of the final best genomes' reinforcers with a one-colour verdict "
        f"{p.cell('evolve', 'one_colour')}; runs whose reinforcers cover all three colours: "
        f"{all3} of {n_runs}", _grade(one, 0.9, 0.5), cmd))

    n_exp = 3
    spec = [x / n_exp for x in p.values("evolve", "specific_experts")]
    sm = float(np.mean(spec)) if spec else math.nan
    out.append(Claim(
        "Each expert follows one colour", "IV, Fig. 3b",
        f"fraction of experts that follow exactly one colour specifically after childhood "
        f"(final best genome, first held-out lifetime): {sm:.2f} (n = {len(spec)} runs)",
        _grade(sm, 0.9, 0.5), cmd))

    match = p.values("evolve", "selector_match")
    lo = p.ci("evolve", "selector_match")[0] if match else math.nan
    mm = float(np.mean(match)) if match else math.nan
    sw = p.junctions("evolve")
    words = (f"on-trail steps of the fitness windows at which the chosen expert is that "
             f"colour's best follower: {p.cell('evolve', 'selector_match')}; ")
    if sw is None:
        words += "switching at junctions not measured"
        sw_ok, sw_lo = True, math.nan
    else:
        words += (f"crossings from one colour's trail to another's after which the chosen "
                  f"expert is the new colour's best follower: {sw['cell']} "
                  f"({sw['crossings']} crossings; `python -m evoimrl.studies.junctions`)")
        sw_ok, sw_lo = sw["mean"] >= 0.8, sw["ci_low"]
    v = (NOT_YET if not match else "reproduced" if mm >= 0.8 and sw_ok else
         "partly" if lo > 1 / n_exp or sw_lo > 1 / n_exp else "not reproduced")
    out.append(Claim(
        "The adult selector picks the expert of the trail the robot is on and switches at "
        "junctions", "IV, Fig. 3c-h", words + f"; chance {1 / n_exp:.2f}", v, cmd))

    for a, b, claim, sec in (
            ("evolve", "flat_ac", "Evolution and learning together beat learning alone (one "
             "flat actor-critic)", "V (ECAL 2007)"),
            ("evolve-small", "evolution_only-small", "... and beat evolution alone (every "
             "weight evolved, no learning); reduced GA scale", "V (ECAL 2007)"),
            ("evolve-small", "evolved_behaviours-small", "Evolving reinforcers works better "
             "than evolving behaviours (the experts' actors); reduced GA scale",
             "V (ECAL 2007)"),
            ("evolve", "handcoded", "Evolved reinforcers beat hand-coded ones (IMRL's salient "
             "events), on held-out lifetime seeds", "V (IMRL)"),
            ("evolve", "random", "Evolved reinforcers beat random ones (the GA's starting "
             "point), on held-out lifetime seeds", "III-D")):
        v, words = p.beats(a, b)
        out.append(Claim(claim, sec, words, v, cmd))

    for conds, claim in ((("evolve-small", "evolve_4experts-small",
                           "evolve_5experts-small", "evolve_6experts-small"),
                          "Robust to 3-6 experts (reduced GA scale)"),
                         (("evolve-small", "evolve_triangles-small", "evolve_squares-small"),
                          "Robust to other floors and tasks (reduced GA scale)")):
        means = [p.mean(c, "fitness") for c in conds]
        ok = sum(m >= 0.6 for m in means)
        v = (NOT_YET if any(math.isnan(m) for m in means) else
             "reproduced" if ok == len(conds) else "partly" if ok else "not reproduced")
        out.append(Claim(claim, "IV", "; ".join(f"{c}: {p.cell(c, 'fitness')}"
                                                for c in conds), v, cmd))

    vs, ws = cr.beats("default-surprise", "default-none", "specialisation")
    vf, wf = cr.beats("default-surprise", "default-none", "fitness")
    n_ok = (vs == "reproduced") + (vf == "reproduced")
    out.append(Claim(
        "Surprise steers childhood: the selector trains the expert that is learning, and "
        "this makes better adults", "III-C, V",
        f"specialisation: {ws}; fitness: {wf}",
        "reproduced" if n_ok == 2 else "partly" if n_ok else "not reproduced",
        "evoimrl study studies/childhood_rewards.toml --out results/childhood_rewards"))

    dyn, none_, off = ("noise_dynamic-surprise", "noise_dynamic-none", "noise_off-surprise")
    hi = cr.ci(dyn, "noise_share")[1]
    below_none = hi < cr.ci(none_, "noise_share")[0]
    below_off = hi < cr.ci(off, "noise_share")[0]
    out.append(Claim(
        "In an unlearnable (noisy) region surprise averages zero, so the selector avoids "
        "training experts there", "V",
        f"share of childhood in the noisy region: surprise {cr.cell(dyn, 'noise_share')}, "
        f"no intrinsic reward {cr.cell(none_, 'noise_share')}; surprise on the same "
        f"rectangle without noise {cr.cell(off, 'noise_share')}",
        "reproduced" if below_none and below_off else "partly" if below_none
        else "not reproduced",
        "evoimrl study studies/childhood_rewards.toml --out results/childhood_rewards"))
    return out
