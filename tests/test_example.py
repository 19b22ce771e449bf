"""The documented Stable-Baselines3 example runs (a few thousand steps)."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("gymnasium")

EXAMPLE = Path(__file__).parents[1] / "examples" / "train_ppo.py"


def test_ppo_example_trains_and_reports():
    r = subprocess.run([sys.executable, str(EXAMPLE), "--steps", "3000"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "PPO steps" in r.stdout and "successes per 5,000 steps" in r.stdout
