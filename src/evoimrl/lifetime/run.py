"""Run one robot's life: the public, typed entry point to the compiled kernel.

``run_lifetime(cfg, genome, seed)`` draws the initial weights and the childhood start pose from
one generator seeded by ``seed`` (an int or a ``numpy.random.SeedSequence``), passes that same
generator to the kernel for every later draw, and returns a :class:`LifetimeResult`.
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evoimrl.config import ACTOR_RULES, CHILD_REWARDS, CONTROLS, SELECTOR_POLICIES, Config
from evoimrl.genomes import (
    existing_experts,
    genome_parts,
    lived_experts_config,
    realise,
    termination,
)
from evoimrl.lifetime import aot
from evoimrl.lifetime import kernels as K
from evoimrl.lifetime.childhood import SKILL_EVERY, WINDOW
from evoimrl.lifetime.fitness import fitness_from_successes, max_successes_per_task
from evoimrl.lifetime.warm import ensure_compiled, install_cache_lock, specialised
from evoimrl.world.robot import retina_centre
from evoimrl.world.world import World, build_world

install_cache_lock()  # processes that compile at the same time: see its docstring


def _kernel(name: str, args: tuple, what: str, n_experts: int):
    """The compiled ``kernels.<name>`` for these arguments: the ahead-of-time module's
    (:func:`evoimrl.lifetime.aot.kernel`, no numba compiler set up in this process) or
    numba's, loaded from its cache (or compiled, said on stderr) before it is returned."""
    fn = aot.kernel(name, args)
    if fn is None:
        fn = getattr(K, name)
        ensure_compiled(fn, args, what, n_experts)
    return fn


@functools.cache
def pcg64_setting() -> int:
    """``I[I_PCG64]`` of this process's settings: ``kernels.pcg64_address()`` (checked once
    per process, the address being the same for all its settings) as the int64 of its bits."""
    return ctypes.c_int64(K.pcg64_address()).value


def kernel_params(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """Pack every parameter the kernel needs into (P floats, I ints)."""
    P = np.zeros(K.N_P)
    P[K.P_ARENA] = cfg.world.arena_size
    P[K.P_INV_RES] = 1.0 / cfg.world.raster_resolution
    P[K.P_MARGIN] = cfg.robot.wall_margin
    P[K.P_MAX_TURN] = math.radians(cfg.robot.max_turn_deg)
    P[K.P_MAX_SPEED] = cfg.robot.max_speed
    P[K.P_SENSOR_NOISE] = cfg.robot.sensor_noise
    P[K.P_MOTOR_NOISE_TURN] = math.radians(cfg.robot.motor_noise_turn_deg)
    P[K.P_MOTOR_NOISE_SPEED] = cfg.robot.motor_noise_speed
    P[K.P_TARGET_R] = cfg.world.target_radius
    P[K.P_PAD] = build_world(cfg.world, cfg.robot).pad
    P[K.P_E_GAMMA] = cfg.experts.discount
    P[K.P_E_LR_CRITIC] = cfg.experts.lr_critic
    P[K.P_E_LR_ACTOR] = cfg.experts.lr_actor
    P[K.P_NOISE_START] = cfg.experts.noise_start
    P[K.P_NOISE_END] = cfg.experts.noise_end
    P[K.P_S_GAMMA] = cfg.selector.discount
    P[K.P_S_LR_CRITIC] = cfg.selector.lr_critic
    P[K.P_S_LR_ACTOR] = cfg.selector.lr_actor
    P[K.P_S_INIT] = cfg.selector.init_weight
    P[K.P_S_ACTOR_TRACE] = cfg.selector.actor_trace
    P[K.P_S_CRITIC_TRACE] = cfg.selector.critic_trace
    P[K.P_ADULT_REWARD] = cfg.selector.adult_reward
    P[K.P_CHILD_REWARD_SCALE] = cfg.selector.child_reward_scale
    P[K.P_S_ENTROPY] = cfg.selector.entropy
    P[K.P_PROGRESS_FAST] = cfg.selector.progress_fast
    P[K.P_PROGRESS_SLOW] = cfg.selector.progress_slow
    P[K.P_PREDICTOR_LR] = cfg.selector.predictor_lr
    region = cfg.world.noise_region
    if region:
        P[K.P_REGION_X0], P[K.P_REGION_Y0], P[K.P_REGION_X1], P[K.P_REGION_Y1] = region
    P[K.P_REGION_DENSITY] = cfg.world.noise_region_density
    P[K.P_CENTRE_AHEAD], P[K.P_CENTRE_LATERAL] = retina_centre(cfg.robot)
    I = np.zeros(K.N_I, dtype=np.int64)  # noqa: E741
    I[K.I_N_EXPERTS] = cfg.experts.n_experts
    I[K.I_CHILD_STEPS] = cfg.childhood_steps
    I[K.I_ADULT_STEPS] = cfg.lifetime.adulthood_steps_per_task
    I[K.I_FITNESS_WINDOW] = cfg.lifetime.fitness_window
    I[K.I_CURVE_BIN] = cfg.lifetime.curve_bin
    I[K.I_ACTOR_RULE] = ACTOR_RULES[cfg.experts.actor_rule]
    I[K.I_SELECTOR_POLICY] = SELECTOR_POLICIES[cfg.selector.policy]
    I[K.I_ADULT_REQUIRES_REPEAT] = int(cfg.lifetime.adult_requires_repeat)
    I[K.I_ADULT_TIMEOUT] = cfg.lifetime.adult_timeout
    I[K.I_CHILD_REWARD] = CHILD_REWARDS[cfg.selector.child_reward]
    I[K.I_CHILD_TRACES] = int(cfg.selector.childhood_traces)
    I[K.I_FLAT] = int(cfg.lifetime.controller == "flat")
    I[K.I_GIVEN_SELECTORS] = int(cfg.evolution.genome == "actors_and_selectors")
    I[K.I_CONTROL] = CONTROLS[cfg.selector.control]
    I[K.I_S_HIDDEN] = cfg.selector.hidden
    P[K.P_E_INIT] = cfg.experts.init_weight
    P[K.P_E_SPEED_BIAS] = cfg.experts.init_speed_bias
    I[K.I_USELESS] = cfg.experts.useless_reinforcers
    I[K.I_USELESS_RANDOM] = int(cfg.experts.useless_kind == "random")
    I[K.I_HAS_REGION] = int(bool(region))
    I[K.I_REGION_DYNAMIC] = int(bool(region) and cfg.world.noise_region_mode == "dynamic")
    I[K.I_WINDOW_START] = cfg.childhood_steps - math.ceil(WINDOW * cfg.childhood_steps)
    # without motor noise, adult commands depend on the (sensed) input pattern alone, a bit
    # mask of up to 63 inputs
    I[K.I_ACTOR_CACHE] = int(cfg.robot.n_inputs <= 63 and cfg.robot.motor_noise_turn_deg == 0
                             and cfg.robot.motor_noise_speed == 0)
    I[K.I_PCG64] = pcg64_setting()
    I[K.I_RETINA_COLUMNS] = len(cfg.robot.retina_columns)
    return P, I


@dataclass(frozen=True)
class InitialState:
    A: np.ndarray  # (N, 2, D) actors
    V: np.ndarray  # (N, D) evaluators
    SU: np.ndarray  # (N + G, D) selector actor (G = selector.sub_selectors)
    su: np.ndarray  # (D,) selector evaluator
    pose: np.ndarray  # childhood start pose x, y, heading (rad)
    hidden: dict | None = None  # selector.hidden > 0: the selector's layers, drawn instead
    # of SU and su (which are then 0): Wa1 (H, D), Wa2 (N, H + 1), Wv1 (H, D), wv2 (H + 1,)
    expert_layers: dict | None = None  # experts.hidden > 0: the experts' layers, drawn
    # instead of A and V (then 0): Wa1 (N, H, D), Wa2 (N, 2, H + 1), Wv1 (N, H, D),
    # wv2 (N, H + 1)


def initial_state(cfg: Config, rng: np.random.Generator) -> InitialState:
    """Lifetime-learned weights U[-a, a] (model.md#controller assumption; the actors'
    translation bias shifted by ``experts.init_speed_bias``), drawn actors, evaluators,
    selector actor, selector evaluator; then the childhood start pose, uniform over the
    arena clear of the walls (assumption: the paper does not say where childhood starts).
    With ``selector.hidden`` = H > 0 the selector's layers are drawn in the place of its two
    weight arrays: Wa1 (H, D), Wa2 (N, H + 1), Wv1 (H, D), wv2 (H + 1,), each U[-a, a];
    with ``experts.hidden`` = H > 0 the experts' layers in the place of A and V: Wa1
    (N, H, D), Wa2 (N, 2, H + 1) (the translation output's bias shifted), Wv1 (N, H, D),
    wv2 (N, H + 1), each U[-a, a]. With ``selector.sub_selectors`` = G the selector's actor
    SU has N + G rows (its children); the sub-selectors start at 0 (kernels.SubSelectors)."""
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    ae, asel = cfg.experts.init_weight, cfg.selector.init_weight
    he = cfg.experts.hidden
    layers = None
    if he > 0:
        layers = {name: rng.uniform(-ae, ae, size=shape) for name, shape in (
            ("Wa1", (n, he, d)), ("Wa2", (n, 2, he + 1)), ("Wv1", (n, he, d)),
            ("wv2", (n, he + 1)))}
        layers["Wa2"][:, 1, -1] += cfg.experts.init_speed_bias
        A, V = np.zeros((n, 2, d)), np.zeros((n, d))
    else:
        A = rng.uniform(-ae, ae, size=(n, 2, d))
        A[:, 1, -1] += cfg.experts.init_speed_bias  # translation unit's bias (assumption)
        V = rng.uniform(-ae, ae, size=(n, d))
    h = cfg.selector.hidden
    n += cfg.selector.sub_selectors  # the selector's children: experts, then sub-selectors
    hidden = None
    if h > 0:
        hidden = {name: rng.uniform(-asel, asel, size=shape) for name, shape in (
            ("Wa1", (h, d)), ("Wa2", (n, h + 1)), ("Wv1", (h, d)), ("wv2", (h + 1,)))}
        SU, su = np.zeros((n, d)), np.zeros(d)
    else:
        SU = rng.uniform(-asel, asel, size=(n, d))
        su = rng.uniform(-asel, asel, size=d)
    m, size = cfg.robot.wall_margin, cfg.world.arena_size
    pose = np.array([rng.uniform(m, size - m), rng.uniform(m, size - m),
                     rng.uniform(0.0, 2 * math.pi)])
    return InitialState(A, V, SU, su, pose, hidden, layers)


@dataclass(frozen=True)
class LifetimeResult:
    fitness: float
    successes: np.ndarray  # (T,) in each task's fitness window
    max_successes: np.ndarray  # (T,)
    curves: np.ndarray  # (T, bins) successes per lifetime.curve_bin adult steps
    trace: np.ndarray | None  # (rows, kernels.N_T) sampled every trace_every steps
    stats: np.ndarray  # (N, 3): childhood choices, learning steps, summed surprise per expert
    actors: np.ndarray  # (N, 2, D) actor weights after childhood
    evaluators: np.ndarray  # (N, D)
    selector: np.ndarray  # (N, D) selector actor after the last task
    childhood: dict | None = None  # measures of evoimrl.lifetime.childhood
    diverged: dict | None = None  # the first non-finite value: phase, step, network
    experts: tuple[int, ...] = ()  # the genome's experts that lived (experts.max_experts);
    # rows of stats, actors, evaluators and selector are theirs, in this order
    decisions: np.ndarray | None = None  # (T + 1, 2): per task, then childhood, the
    # selector's choices and the returns to the start (selector.control)
    selector_layers: dict | None = None  # selector.hidden > 0: the last task's selector,
    # Wa1 (H, D), Wa2 (N, H + 1), Wv1 (H, D), wv2 (H + 1,) (initial_state's shapes)
    expert_layers: dict | None = None  # experts.hidden > 0: the experts after childhood,
    # Wa1 (N, H, D), Wa2 (N, 2, H + 1), Wv1 (N, H, D), wv2 (N, H + 1) (``actors`` is then 0)
    sub_selectors: dict | None = None  # selector.sub_selectors = G > 0: the sub-selectors
    # after the life (frozen in adulthood), actors W (G, N, D) and evaluators v (G, D); then
    # stats and selector have a row per child of the selector (N experts, then G)

    def decisions_per_trial(self) -> float:
        """The selector's adult choices per trial (start to success or timeout; the trial
        under way at a task's end counts too)."""
        d = self.decisions[:-1]
        return float(d[:, 0].sum() / (d[:, 1] + 1).sum())

    def to_dict(self) -> dict:
        out = {
            "fitness": self.fitness,
            "successes": self.successes.astype(int).tolist(),
            "max_successes": self.max_successes.astype(int).tolist(),
            "diverged": self.diverged,
        }
        if self.childhood is not None:
            out["childhood"] = self.childhood
        if self.decisions is not None:
            out["experts"] = list(self.experts)
            out["decisions_per_trial"] = self.decisions_per_trial()
        return out


def child_names(cfg: Config) -> list[str]:
    """The selector's children, in the order of its outputs and of a result's ``stats``:
    ``expert k`` for each expert, then ``sub-selector g`` (``selector.sub_selectors``)."""
    return ([f"expert {k}" for k in range(cfg.experts.n_experts)]
            + [f"sub-selector {g}" for g in range(cfg.selector.sub_selectors)])


def lived_config(cfg: Config, result: LifetimeResult) -> Config:
    """The configuration of the experts a life had: ``cfg``, or with ``experts.max_experts``
    the one of the experts that lived (``n_experts`` = their number; :func:`realise`)."""
    if cfg.experts.max_experts == 0:
        return cfg
    return lived_experts_config(cfg, len(result.experts))


def as_generator(seed: int | np.random.SeedSequence | np.random.Generator) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.Generator(np.random.PCG64(seed))


def _prepare(cfg: Config, world: World, genome: np.ndarray,
             seed: int | np.random.SeedSequence | np.random.Generator, trace_every: int,
             actors: np.ndarray | None, measures: bool = False) -> K.Lane:
    """One lifetime's kernel lane: its initial weights and start pose drawn from its own
    generator (which the kernel then draws from), its outputs and its scratch space."""
    R, evolved_actors, selectors = genome_parts(cfg, genome)
    rng = as_generator(seed)
    st = initial_state(cfg, rng)
    if evolved_actors is not None:
        st.A[:] = evolved_actors
    if actors is not None:
        if cfg.experts.hidden > 0:
            raise ValueError("actors: given 2-layer actors need experts.hidden = 0")
        given = np.asarray(actors, dtype=np.float64)
        if given.shape != st.A.shape:
            raise ValueError(f"actors: shape must be {st.A.shape}, got {given.shape}")
        st.A[:] = given
    n_tasks = len(world.tasks)
    steps = cfg.lifetime.adulthood_steps_per_task
    bins = math.ceil(steps / cfg.lifetime.curve_bin)
    rows = 0
    if trace_every > 0:
        rows = math.ceil(cfg.childhood_steps / trace_every) + n_tasks * math.ceil(
            steps / trace_every)
    # the kernel keeps weights input-major (D, units): one pass over the active inputs
    # computes every unit of a network
    n, d = st.A.shape[0], st.A.shape[2]
    nc = n + cfg.selector.sub_selectors  # the selector's children (kernels.SubSelectors)
    S0 = np.zeros((0, d, n)) if selectors is None else np.ascontiguousarray(
        selectors.transpose(0, 2, 1))
    A, V = np.zeros((d, 2 * nc)), np.zeros((d, nc))  # (a sub-selector's columns: unused)
    A[:, :2 * n] = st.A.transpose(2, 0, 1).reshape(d, 2 * n)
    V[:, :n] = st.V.T
    return K.Lane(R=np.ascontiguousarray(R.T), A=A, V=V, SU=np.ascontiguousarray(st.SU.T),
                  su=np.ascontiguousarray(st.su.reshape(d, 1)), rng=rng, start_pose=st.pose,
                  successes=np.zeros(n_tasks, dtype=np.int64), curves=np.zeros((n_tasks, bins)),
                  trace=np.zeros((rows, K.N_T)), stats=np.zeros((nc, 3)),
                  work=K.workspace(nc, d),
                  child=K.childhood_space(nc, d, cfg.childhood_steps, cfg.lifetime.curve_bin,
                                          snap_every(cfg, measures)),
                  S0=S0, B=termination(cfg, genome), decisions=np.zeros((n_tasks + 1, 2)),
                  SH=_hidden(cfg, st), EH=kernel_expert_layers(cfg, st.expert_layers),
                  Q=K.sub_selectors(n, d, cfg.selector.sub_selectors))


def kernel_expert_layers(cfg: Config, layers: dict | None) -> K.ExpertLayers:
    """The kernel's :class:`~evoimrl.lifetime.kernels.ExpertLayers` (input-major) from the
    experts' layers in :class:`InitialState`'s shapes (None: experts.hidden = 0, empty)."""
    n, d = cfg.experts.n_experts, cfg.robot.n_inputs + 1
    h = cfg.experts.hidden
    eh = K.expert_layers(n, d, h)
    if layers is not None:
        eh.Wa1[:] = layers["Wa1"].transpose(2, 0, 1).reshape(d, n * h)
        eh.Wa2[:] = layers["Wa2"].transpose(2, 0, 1).reshape(h + 1, 2 * n)
        eh.Wv1[:] = layers["Wv1"].transpose(2, 0, 1).reshape(d, n * h)
        eh.wv2[:] = layers["wv2"].T
    return eh


def _expert_layers_out(cfg: Config, eh: K.ExpertLayers) -> dict | None:
    """:func:`kernel_expert_layers` reversed (None with experts.hidden = 0)."""
    h = cfg.experts.hidden
    if h == 0:
        return None
    d, n = eh.Wa1.shape[0], eh.wv2.shape[1]
    return {"Wa1": eh.Wa1.reshape(d, n, h).transpose(1, 2, 0).copy(),
            "Wa2": eh.Wa2.reshape(h + 1, n, 2).transpose(1, 2, 0).copy(),
            "Wv1": eh.Wv1.reshape(d, n, h).transpose(1, 2, 0).copy(), "wv2": eh.wv2.T.copy()}


def _hidden(cfg: Config, st: InitialState) -> K.Hidden:
    """The kernel's hidden-layer selector (input-major) from the initial state's layers."""
    n, d = st.SU.shape
    sh = K.hidden_selector(n, d, cfg.selector.hidden)
    if st.hidden is not None:
        sh.Wa1[:] = st.hidden["Wa1"].T
        sh.Wa2[:] = st.hidden["Wa2"].T
        sh.Wv1[:] = st.hidden["Wv1"].T
        sh.wv2[:, 0] = st.hidden["wv2"]
    return sh


def _divergence(cfg: Config, world: World, d: np.ndarray) -> dict | None:
    """The kernel's record of the first non-finite value, in words (None: none)."""
    if d[0] == -2.0:
        return None
    phase = "childhood" if d[0] == -1.0 else world.tasks[int(d[0])].name
    n = cfg.experts.n_experts
    network = ("selector" if d[2] == -1.0 else f"expert {int(d[2])}" if d[2] < n
               else f"sub-selector {int(d[2]) - n}")
    return {"phase": phase, "step": int(d[1]), "network": network}


def snap_every(cfg: Config, measures: bool) -> int:
    """Childhood steps between two snapshots of the actors for the time to skill (0: none):
    only for ``measures``, and not with experts.hidden > 0 (the snapshots hold the 2-layer
    actors only, so the time to skill is not measured there) nor with sub-selectors."""
    plain = cfg.experts.hidden == 0 and cfg.selector.sub_selectors == 0
    return SKILL_EVERY if measures and plain else 0


def _time_to_skill(cfg: Config, lane: K.Lane) -> list[int | None]:
    """Per expert, the first actor snapshot (every SKILL_EVERY childhood steps, then the
    actors at the end of childhood) at which it follows some colour specifically
    (:func:`diagnostics.follows_specifically`)."""
    from evoimrl.lifetime.diagnostics import expert_skill, follows_specifically

    d, n = lane.V.shape
    snaps = [*lane.child.snaps, lane.A]
    steps = [i * SKILL_EVERY for i in range(len(snaps) - 1)] + [cfg.childhood_steps]
    out: list[int | None] = [None] * n
    for snap, t in zip(snaps, steps, strict=True):
        actors = snap.reshape(d, n, 2).transpose(1, 2, 0)
        for k in range(n):
            if out[k] is not None:
                continue
            table = np.zeros((n, 3, 2))
            for c in range(3):
                sk = expert_skill(cfg, actors, k, c)
                table[k, c] = sk["on_colour"], sk["speed"]
            if any(follows_specifically(table, k, c) for c in range(3)):
                out[k] = t
        if all(v is not None for v in out):
            break
    return out


def _result(cfg: Config, world: World, lane: K.Lane, used: int, trace_every: int,
            measures: bool = False, alive: tuple[int, ...] = ()) -> LifetimeResult:
    from evoimrl.lifetime.childhood import measures as childhood_measures

    d, n = lane.V.shape[0], lane.Q.p_prev.shape[0]  # (N experts; V has a column per child)
    mx = max_successes_per_task(cfg, world.tasks)
    diverged = _divergence(cfg, world, lane.child.diverged)
    ch = lane.child
    childhood = childhood_measures(ch.counts, ch.bins, int(ch.noise[0]), cfg.childhood_steps,
                                   bool(cfg.world.noise_region))
    if snap_every(cfg, measures) > 0:
        childhood["time_to_skill"] = _time_to_skill(cfg, lane)
    return LifetimeResult(
        fitness=0.0 if diverged else fitness_from_successes(lane.successes, mx),
        successes=lane.successes, max_successes=mx, curves=lane.curves,
        trace=lane.trace[:used] if trace_every > 0 else None, stats=lane.stats,
        actors=lane.A[:, :2 * n].reshape(d, n, 2).transpose(1, 2, 0).copy(),
        evaluators=lane.V[:, :n].T.copy(),
        selector=lane.SU.T.copy(), childhood=childhood, diverged=diverged,
        experts=alive or tuple(range(n)), decisions=_decisions(cfg, lane),
        selector_layers=None if cfg.selector.hidden == 0 else {
            "Wa1": lane.SH.Wa1.T.copy(), "Wa2": lane.SH.Wa2.T.copy(),
            "Wv1": lane.SH.Wv1.T.copy(), "wv2": lane.SH.wv2[:, 0].copy()},
        expert_layers=_expert_layers_out(cfg, lane.EH),
        sub_selectors=None if cfg.selector.sub_selectors == 0 else {
            "W": lane.Q.W.reshape(d, -1, n).transpose(1, 2, 0).copy(),
            "v": lane.Q.v.T.copy()})


def _decisions(cfg: Config, lane: K.Lane) -> np.ndarray:
    """The lane's choices and returns per task and in childhood; with a choice every step
    the kernel does not count the choices: they are the steps."""
    d = lane.decisions.copy()
    if cfg.selector.control == "step":
        d[:-1, 0] = cfg.lifetime.adulthood_steps_per_task
        d[-1, 0] = cfg.childhood_steps
    return d


def _setting(cfg: Config, world: World, trace_every: int, measures: bool = False
             ) -> K.Setting:
    P, I = kernel_params(cfg)
    I[K.I_TRACE_EVERY] = trace_every
    I[K.I_SNAP_EVERY] = snap_every(cfg, measures)
    return K.Setting(P, I, world.raster, world.ahead, world.lateral, world.task_array)


def kernel_numbers(*cfgs: Config) -> list[int]:
    """One number of the selector's children (experts.n_experts + selector.sub_selectors) for
    each compiled kernel that runs with these configurations could use: with
    ``experts.max_experts`` a genome lives with any number of experts from 1 to it. Warming
    these (:func:`evoimrl.lifetime.warm.warm_up`) loads or compiles every kernel such a run
    needs, once, before its workers start."""
    own = specialised()
    served: dict[int, int] = {}
    for cfg in cfgs:
        top = cfg.experts.max_experts or cfg.experts.n_experts
        low = 1 if cfg.experts.max_experts else cfg.experts.n_experts
        for n in range(low, top + 1):
            c = n + cfg.selector.sub_selectors
            served.setdefault(K.compiled_for(c, own), c)
    return sorted(served.values())


def run_lifetime(cfg: Config, genome: np.ndarray,
                 seed: int | np.random.SeedSequence | np.random.Generator = 0,
                 trace_every: int = 0, actors: np.ndarray | None = None,
                 measures: bool = False) -> LifetimeResult:
    """One full life (childhood then every task) of a robot with reinforcers ``genome`` (or
    the weights ``evolution.genome`` names: :func:`evoimrl.genomes.genome_parts`).

    ``actors`` (N, 2, D), if given, replace the drawn initial actor weights (the draws are
    still made, so the rest of the run sees the same random stream); with
    ``lifetime.childhood_steps_per_expert = 0`` this runs adulthood with given experts
    (refused with ``experts.hidden`` > 0: they are 2-layer actors).
    ``measures``: also each expert's time to skill (``result.childhood["time_to_skill"]``,
    not with ``experts.hidden`` > 0; the rest of the childhood measures are always there).
    A life whose weights become non-finite has fitness 0 and says where
    (``result.diverged``)."""
    world = build_world(cfg.world, cfg.robot)
    alive = tuple(int(i) for i in existing_experts(cfg, genome))
    cfg, genome = realise(cfg, genome)
    lane = _prepare(cfg, world, genome, seed, trace_every, actors, measures)
    nc = cfg.experts.n_experts + cfg.selector.sub_selectors  # the selector's children
    args = (_setting(cfg, world, trace_every, measures), lane, K.experts_tag(nc, specialised()))
    used = _kernel("lifetime_kernel", args, "lifetime kernel", nc)(*args)
    return _result(cfg, world, lane, used, trace_every, measures, alive)


def lanes_cover(cfg: Config, setting: K.Setting) -> bool:
    """Whether lives of ``cfg`` (after :func:`evoimrl.genomes.realise`) in ``setting`` can
    live their adulthood four at a time in lanes (:func:`kernels.lanes_cover`, and a retina
    of rows x columns: :func:`retina_grid`)."""
    n = cfg.experts.n_experts + cfg.selector.sub_selectors
    return bool(K.lanes_cover(setting.P, setting.I, 3 * setting.ahead.shape[0], n,
                              cfg.experts.n_experts, specialised())
                and retina_grid(setting, int(setting.I[K.I_RETINA_COLUMNS])))


def retina_grid(setting: K.Setting, ncols: int) -> bool:
    """Whether the setting's retina is a grid of ``ncols`` columns that
    ``kernels.v_retina_grid`` reads: ``ahead`` each row's distance repeated, ``lateral`` the
    columns tiled, as ``evoimrl.world.robot.retina_points`` makes them."""
    ahead, lateral = setting.ahead, setting.lateral
    n = ahead.shape[0]
    if not 1 <= ncols <= K.GRID_COLUMNS or n == 0 or n % ncols:
        return False
    return bool(np.array_equal(ahead, np.repeat(ahead[::ncols], ncols))
                and np.array_equal(lateral, np.tile(lateral[:ncols], n // ncols)))


def run_lifetimes(cfg: Config, genomes: Sequence[np.ndarray],
                  seeds: Sequence[int | np.random.SeedSequence | np.random.Generator],
                  trace_every: int = 0) -> list[LifetimeResult]:
    """The lives of robots with reinforcers ``genomes[i]`` and seeds ``seeds[i]``, each with
    its own generator: each result is the one :func:`run_lifetime` gives for that genome and
    seed alone, bit for bit, whatever the batch and its order. Every 4 lives of one setting
    that :func:`lanes_cover` accepts live their adulthood together in the lanes of vector
    instructions (``kernels.lifetime_lanes``; their adult steps in 0.8 of the time one after
    the other: docs/performance.md), and so do the 1 to 3 left over, with idle places; the
    others live one after the other (``kernels.lifetime_kernel``)."""
    if len(genomes) != len(seeds):
        raise ValueError(f"{len(genomes)} genomes but {len(seeds)} seeds")
    world = build_world(cfg.world, cfg.robot)
    settings: dict[int, K.Setting] = {}  # per number of living experts (experts.max_experts)
    own = specialised()
    results: list[LifetimeResult | None] = [None] * len(genomes)
    waiting: dict[int, list[tuple[int, Config, K.Lane, tuple[int, ...], np.ndarray]]] = {}

    def alone(i: int, cfg_g: Config, n: int, lane: K.Lane, alive: tuple[int, ...]) -> None:
        args = (settings[n], lane, K.experts_tag(n, own))
        used = _kernel("lifetime_kernel", args, "lifetime kernel", n)(*args)
        results[i] = _result(cfg_g, world, lane, used, trace_every, alive=alive)

    def in_lanes(n: int, group: list[tuple[int, Config, K.Lane, tuple[int, ...], np.ndarray]]
                 ) -> None:
        lanes = [lane for _, _, lane, _, _ in group]
        if len(lanes) < K.LANES:  # a spare lane in the idle places (kernels.lifetime_lanes)
            idle = _prepare(group[0][1], world, group[0][4], 0, trace_every, None)
            lanes += [idle] * (K.LANES - len(lanes))
        args = (settings[n], tuple(lanes), K.experts_tag(n, own), *K.lanes_scratch(),
                (1 << len(group)) - 1)
        rows = _kernel("lifetime_lanes", args, "lifetime kernel in lanes", n)(*args)
        rows = rows[:len(group)]
        for (j, cfg_j, lane_j, alive_j, _), used in zip(group, rows, strict=True):
            results[j] = _result(cfg_j, world, lane_j, used, trace_every, alive=alive_j)

    for i, (g, s) in enumerate(zip(genomes, seeds, strict=True)):
        alive = tuple(int(v) for v in existing_experts(cfg, g))
        cfg_g, g = realise(cfg, g)
        n = cfg_g.experts.n_experts + cfg_g.selector.sub_selectors  # the selector's children
        if n not in settings:
            settings[n] = _setting(cfg_g, world, trace_every)
        lane = _prepare(cfg_g, world, g, s, trace_every, None)
        if not lanes_cover(cfg_g, settings[n]):
            alone(i, cfg_g, n, lane, alive)
            continue
        group = waiting.setdefault(n, [])
        group.append((i, cfg_g, lane, alive, g))
        if len(group) == K.LANES:
            in_lanes(n, waiting.pop(n))
    for n, group in waiting.items():  # fewer than 4 left: in lanes, the other places idle
        in_lanes(n, group)
    return results  # type: ignore[return-value]
