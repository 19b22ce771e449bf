"""Figures and the HTML report of a smoke run: files exist and are not trivial; the report
renders in headless Chromium with every figure loaded and no console errors."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from evoimrl.config import load_config  # noqa: E402
from evoimrl.evolution.evaluate import InlineExecutor  # noqa: E402
from evoimrl.evolution.rundir import RunDir  # noqa: E402
from evoimrl.evolution.runner import evolve  # noqa: E402
from evoimrl.genomes import handcoded_genome  # noqa: E402
from evoimrl.lifetime import kernels as K  # noqa: E402
from evoimrl.lifetime.run import run_lifetime  # noqa: E402
from evoimrl.plots import figures as F  # noqa: E402
from evoimrl.world.world import build_world  # noqa: E402

EVOIMRL = [sys.executable, "-m", "evoimrl.cli"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig") / "run"
    evolve(load_config("smoke"), RunDir(out), 3, InlineExecutor(), quiet=True)
    return out


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_figures_command_writes_every_figure(run_dir):
    r = subprocess.run([*EVOIMRL, "figures", str(run_dir)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "[7/7]" in r.stderr  # progress shown
    for name in ("floor", "childhood", "childhood_measures", "adult_trials", "reinforcers",
                 "selector", "fitness"):
        png, svg = run_dir / "figures" / f"{name}.png", run_dir / "figures" / f"{name}.svg"
        w, h = png_size(png)
        assert w > 400 and h > 300, name
        assert png.stat().st_size > 10_000 and svg.stat().st_size > 10_000, name


def test_figures_for_a_single_genome(tmp_path):
    from evoimrl.genomes import save_genome
    cfg = load_config("smoke")
    g = tmp_path / "g.npz"
    save_genome(g, handcoded_genome(cfg))
    r = subprocess.run([*EVOIMRL, "figures", "--genome", str(g), "--preset", "smoke", "--out",
                        str(tmp_path / "figs"), "--format", "png", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "figs").glob("*.png"))) == 6  # no fitness without a run


def test_trajectory_windows_hold_the_expected_points():
    cfg = load_config("smoke")
    res = run_lifetime(cfg, handcoded_genome(cfg), 1, trace_every=5)
    first, last = F.childhood_windows(res, 300)
    assert len(first) == 60 and 59 <= len(last) <= 61  # one sample every 5 steps
    assert first[0, K.T_STEP] == 0 and last[-1, K.T_STEP] == cfg.childhood_steps - 5
    for ti in range(len(res.successes)):
        trial = F.last_trial(res, ti)
        assert len(trial) > 0
        if res.curves[ti].sum() >= 2:  # a complete trial starts at the start pose
            start = np.array(build_world(cfg.world, cfg.robot).tasks[ti].start)
            # sampled every 5 steps: the first sample is within 4 steps of 2 cm of the start
            assert np.hypot(*(trial[0, [K.T_X, K.T_Y]] - start)) <= 8.0 + 1e-9
            # and the last within 5 steps of the target
            target = np.array(build_world(cfg.world, cfg.robot).tasks[ti].target)
            dist = np.hypot(*(trial[-1, [K.T_X, K.T_Y]] - target))
            assert dist <= cfg.world.target_radius + 10.0 + 1e-9


def test_reinforcer_verdicts():
    cfg = load_config("smoke")
    g = handcoded_genome(cfg)
    assert [F.reinforcer_verdict(w, cfg) for w in g] == ["red", "green", "blue"]
    assert F.reinforcer_verdict(np.zeros(37), cfg) == "none"


def test_bad_format_and_missing_run_are_clear(tmp_path, run_dir):
    r = subprocess.run([*EVOIMRL, "figures", str(run_dir), "--format", "gif"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--format" in r.stderr
    r = subprocess.run([*EVOIMRL, "figures", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_report_draws_the_svgs_too_when_asked(tmp_path):
    """``make run``'s one drawing: report --format png,svg leaves what figures leaves."""
    out = tmp_path / "run"
    evolve(load_config("smoke"), RunDir(out), 4, InlineExecutor(), quiet=True)
    r = subprocess.run([*EVOIMRL, "report", str(out), "--format", "png,svg", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from evoimrl.plots.make import FIGURES

    for name in FIGURES:
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{name}.{ext}").stat().st_size > 10_000, (name, ext)
    assert (out / "report.html").read_text().count("data:image/png;base64,") == len(FIGURES)
    for bad in ("svg", "gif", ""):  # the page embeds PNG files
        r = subprocess.run([*EVOIMRL, "report", str(out), "--format", bad],
                           capture_output=True, text=True)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--format" in r.stderr, \
            (bad, r.stderr)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_report_renders_in_headless_chromium(run_dir, tmp_path):
    r = subprocess.run([*EVOIMRL, "report", str(run_dir), "--quiet"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    page = run_dir / "report.html"
    text = page.read_text()
    from evoimrl.plots.make import FIGURES
    from evoimrl.plots.report import CAPTIONS

    assert set(CAPTIONS) == set(FIGURES)  # every figure drawn is shown
    n = len(FIGURES)
    assert text.count("data:image/png;base64,") == n and "<h2>Per generation</h2>" in text
    for name in FIGURES:
        assert f"<figure id='{name}'>" in text
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium; .ci/run does this)")
    out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                          "--disable-quic", "--no-first-run", "--disable-background-networking",
                          "--disable-component-update", "--disable-sync",
                          f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr",
                          "--v=0", "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert f'data-images-loaded="{n}/{n}"' in out.stdout, out.stderr[-2000:]
    console = [ln for ln in out.stderr.splitlines() if "CONSOLE" in ln]
    assert not console, console


def test_animate_writes_a_gif_with_one_frame_per_sample(tmp_path):
    from PIL import Image

    from evoimrl.plots.animate import HEADER_PX

    out = tmp_path / "robot.gif"
    r = subprocess.run([*EVOIMRL, "animate", "--reinforcers", "handcoded", "--preset", "smoke",
                        "--phase", "child-end", "--steps", "300", "--every", "5", "--out",
                        str(out), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.n_frames == 60 and im.size == (480, 480 + HEADER_PX)  # text strip on top
    r = subprocess.run([*EVOIMRL, "animate", "--reinforcers", "handcoded", "--preset", "smoke",
                        "--out", str(tmp_path / "x.avi")], capture_output=True, text=True)
    assert r.returncode == 2 and ".gif or .mp4" in r.stderr
    r = subprocess.run([*EVOIMRL, "animate", "--reinforcers", "handcoded", "--preset", "smoke",
                        "--phase", "T9", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "--phase" in r.stderr


def test_floor_has_one_panel_per_task_with_its_route_and_a_legend():
    cfg = load_config("smoke")
    tasks = build_world(cfg.world, cfg.robot).tasks
    fig = F.fig_floor(cfg)
    panels = [ax for ax in fig.axes if ax.axison]
    assert len(panels) == len(tasks) and len(fig.legends) == 1
    for ax, t in zip(panels, tasks, strict=True):
        route = ax.lines[0].get_xydata()
        np.testing.assert_allclose(route, t.waypoints)  # the zigzag, not a straight arrow
        assert len(route) == len(t.route) + 1
    labels = [tx.get_text() for tx in fig.legends[0].get_texts()]
    assert any("start" in s for s in labels) and any("target" in s for s in labels)


def test_multi_panel_figures_have_one_legend_for_all_panels():
    cfg = load_config("smoke")
    res = run_lifetime(cfg, handcoded_genome(cfg), 1, trace_every=5)
    for fig in (F.fig_childhood(cfg, res), F.fig_adult_trials(cfg, res)):
        assert len(fig.legends) == 1
        labels = [tx.get_text() for tx in fig.legends[0].get_texts()]
        assert [s for s in labels if s.startswith("expert")] == ["expert 0", "expert 1",
                                                                  "expert 2"]
