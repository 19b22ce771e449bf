"""``evoimrl animate``: a GIF (or MP4) of the robot, its retina patch and the chosen expert."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from evoimrl.config import Config, ConfigError
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.run import child_names, run_lifetime
from evoimrl.world.world import build_world

EXPERT_RGB = np.array([[0, 0, 0], [127, 63, 191], [224, 128, 0], [0, 128, 128],
                       [191, 63, 127], [96, 96, 96], [63, 127, 191], [127, 127, 0]],
                      dtype=np.uint8)


def _disc(img, x, y, r, colour, ring=False):
    h, w = img.shape[:2]
    y0, y1 = max(0, int(y - r - 1)), min(h, int(y + r) + 2)
    x0, x1 = max(0, int(x - r - 1)), min(w, int(x + r) + 2)
    if y0 >= y1 or x0 >= x1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d2 = (xx + 0.5 - x) ** 2 + (yy + 0.5 - y) ** 2
    mask = (d2 <= r * r) & ((d2 >= (r - 2) ** 2) if ring else True)
    img[y0:y1, x0:x1][mask] = colour


HEADER_PX = 56  # the text strip above the floor: step, phase, chosen expert, legend
START_RGB = np.array([0, 0, 0], dtype=np.uint8)
TARGET_RGB = np.array([255, 200, 0], dtype=np.uint8)


def _header(width: int, names: list[str], text: str, chosen: int, task_legend: str = ""
            ) -> np.ndarray:
    """A white strip with ``text`` on the first line, a legend of expert colours (the chosen
    one underlined) on the second, and ``task_legend`` (start and target rings) on the
    third."""
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (width, HEADER_PX), (255, 255, 255))
    d = ImageDraw.Draw(img)
    d.text((6, 3), text, fill=(0, 0, 0))
    x = 6
    for k, label in enumerate(names):
        col = tuple(int(v) for v in EXPERT_RGB[k % len(EXPERT_RGB)])
        d.rectangle((x, 24, x + 9, 33), fill=col)
        d.text((x + 13, 23), label, fill=(0, 0, 0))
        w = int(d.textlength(label)) + 13
        if k == chosen:
            d.line((x, 37, x + w, 37), fill=(0, 0, 0), width=2)
        x += w + 14
    if task_legend:
        d.ellipse((6, 41, 16, 51), outline=tuple(int(v) for v in START_RGB), width=2)
        d.text((20, 40), "start", fill=(0, 0, 0))
        x = 26 + int(d.textlength("start"))
        d.ellipse((x, 41, x + 10, 51), outline=tuple(int(v) for v in TARGET_RGB), width=3)
        d.text((x + 14, 40), task_legend, fill=(0, 0, 0))
    return np.asarray(img)


def _phase_text(phase: int, task_names: list[str]) -> str:
    return "childhood" if phase < 0 else f"adulthood, task {task_names[phase]}"


def frames(cfg: Config, rows: np.ndarray, scale: int = 2) -> list[np.ndarray]:
    """One RGB frame per trace row: a strip with the step, the phase (or task) and the chosen
    expert above a legend of expert colours; below it the floor, the robot ring in the chosen
    expert's colour, the retina sampling points, and the path so far."""
    from evoimrl.plots.figures import floor_image

    world = build_world(cfg.world, cfg.robot)
    names = [t.name for t in world.tasks]
    children = child_names(cfg)  # the experts, then any sub-selectors
    base = np.kron(floor_image(world.floor), np.ones((scale, scale, 1), dtype=np.uint8))
    task_legend = ""
    if len(rows) and rows[0, K.T_PHASE] >= 0:  # a task: its start and target rings
        task = world.tasks[int(rows[0, K.T_PHASE])]
        (sx, sy), (tx, ty) = task.start, task.target
        _disc(base, sx * scale, sy * scale, 6 * scale, START_RGB, ring=True)
        rt = cfg.world.target_radius
        _disc(base, tx * scale, ty * scale, rt * scale, TARGET_RGB, ring=True)
        task_legend = f"target (success within {rt:g} cm)"
    path = base.copy()
    out = []
    r = cfg.robot.diameter / 2
    for row in rows:
        x, y, h, k = row[K.T_X], row[K.T_Y], row[K.T_HEADING], int(row[K.T_EXPERT])
        col = EXPERT_RGB[k % len(EXPERT_RGB)]
        _disc(path, x * scale, y * scale, 1.0 * scale, col)
        img = path.copy()
        _disc(img, x * scale, y * scale, r * scale, col, ring=True)
        c, s = math.cos(h), math.sin(h)
        for a, lat in zip(world.ahead, world.lateral, strict=True):
            _disc(img, (x + a * c - lat * s) * scale, (y + a * s + lat * c) * scale,
                  1.3 * scale, col)
        text = (f"step {int(row[K.T_STEP]):,} of {_phase_text(int(row[K.T_PHASE]), names)}"
                f"   chosen: {children[k]}")
        head = _header(img.shape[1], children, text, k, task_legend)
        out.append(np.ascontiguousarray(np.concatenate([head, img[::-1]], axis=0)))
    return out


def write_animation(images: list[np.ndarray], out: Path, fps: int) -> None:
    if out.suffix == ".gif":
        from PIL import Image

        pil = [Image.fromarray(f) for f in images]
        pil[0].save(out, save_all=True, append_images=pil[1:], duration=int(1000 / fps), loop=0,
                    optimize=False)
    elif out.suffix == ".mp4":
        try:
            import imageio.v2 as imageio
        except ImportError:
            raise ConfigError("--out .mp4 needs imageio and imageio-ffmpeg: "
                              "pip install -e '.[video]' imageio-ffmpeg in the evoimrl "
                              "clone") from None
        imageio.mimwrite(out, images, fps=fps)
    else:
        raise ConfigError(f"--out {out}: must end in .gif or .mp4")


def animate(cfg: Config, genome: np.ndarray, seed: int, out: Path, phase: str, steps: int,
            every: int, fps: int, quiet: bool = False) -> Path:
    """Replay the lifetime and animate ``steps`` steps of ``phase``: "child-start",
    "child-end", or a task name (its last ``steps`` steps of adulthood)."""
    if out.suffix not in (".gif", ".mp4"):
        raise ConfigError(f"--out {out}: must end in .gif or .mp4")
    names = [t.name for t in build_world(cfg.world, cfg.robot).tasks]
    if phase not in ("child-start", "child-end", *names):
        raise ConfigError(f"--phase: must be child-start, child-end or one of {names}, "
                          f"got {phase!r}")
    if not quiet:
        print("replaying the lifetime ...", file=sys.stderr, flush=True)
    res = run_lifetime(cfg, genome, seed, trace_every=every)
    tr = res.trace
    if phase.startswith("child"):
        rows = tr[tr[:, K.T_PHASE] == -1]
        rows = rows[: steps // every] if phase == "child-start" else rows[-(steps // every):]
    else:
        rows = tr[tr[:, K.T_PHASE] == names.index(phase)][-(steps // every):]
    if not quiet:
        print(f"drawing {len(rows)} frames ...", file=sys.stderr, flush=True)
    write_animation(frames(cfg, rows), out, fps)
    if not quiet:
        print(f"wrote {out}", file=sys.stderr)
    return out
