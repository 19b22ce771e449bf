"""Readable reference of one lifetime step, in plain Python and dense NumPy vectors.

Same model and same order of random draws as the compiled kernel
(:mod:`evoimrl.lifetime.kernels`), written for reading, not for speed (~10^4 slower).
Tests step both with generators in the same state and compare poses, choices and weights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from evoimrl.config import Config
from evoimrl.learners import intrinsic
from evoimrl.learners.expert import HiddenExpert, actor_output, expert_update, hidden_expert_update
from evoimrl.learners.reinforcer import reinforcer_output
from evoimrl.learners.selector import (
    HiddenSelector,
    choose,
    greedy_choice,
    hidden_choose,
    hidden_update,
    selector_update,
)
from evoimrl.world.floor import Floor
from evoimrl.world.robot import (
    colour_context,
    hits_wall,
    in_region,
    motor_command,
    move,
    read_retina,
    retina_points,
)
from evoimrl.world.tasks import Task


@dataclass
class ReferenceState:
    """Everything that changes during a life."""

    pose: np.ndarray  # x, y (cm), heading (rad)
    A: np.ndarray  # (N, 2, D) actors
    V: np.ndarray  # (N, D) evaluators
    SU: np.ndarray  # (N, D) selector actor
    su: np.ndarray  # (D,) selector evaluator
    EU: np.ndarray = field(default=None)  # type: ignore[assignment]
    eu: np.ndarray = field(default=None)  # type: ignore[assignment]
    x_prev: np.ndarray | None = None
    k_prev: int = -1
    out_prev: np.ndarray | None = None
    a_prev: np.ndarray | None = None
    y_prev: np.ndarray | None = None
    since: int = 0  # adult steps since the last return to the start pose
    c_prev: int = 3  # context (colour under the retina) of the previous step
    # childhood-reward state (learners/intrinsic.py): reinforcer predictors (N, D), fast and
    # slow competence (N, contexts), surprise baselines (N, contexts)
    Wp: np.ndarray = field(default=None)  # type: ignore[assignment]
    Cf: np.ndarray = field(default=None)  # type: ignore[assignment]
    Cs: np.ndarray = field(default=None)  # type: ignore[assignment]
    B: np.ndarray = field(default=None)  # type: ignore[assignment]
    # prolonged control (selector.control = persist): each expert's termination probability,
    # the input and outputs of the selector's last choice, the option's discounted reward so
    # far, gamma^(rewards so far), rewards so far, and whether the next adult step chooses
    beta: np.ndarray = field(default=None)  # type: ignore[assignment]
    x_d: np.ndarray | None = None
    out_d: np.ndarray | None = None
    g_ret: float = 0.0
    g_acc: float = 1.0
    experts: list[HiddenExpert] | None = None  # experts.hidden > 0: the experts (A, V unused)
    n_learned: int = 0
    decide: bool = True
    choices: int = 0  # the selector's choices so far
    net: HiddenSelector | None = None  # selector.hidden > 0: the selector (SU, su unused)
    # selector.sub_selectors = G > 0 (docs/model.md#recursive-hierarchy): the selector's
    # children are the N experts, then G sub-selectors (SU has N + G rows); sub-selector g's
    # softmax actor QW[g] (N, D) and evaluator Qv[g] (D,), its outputs at the current and the
    # previous step, and the expert that acted at the previous step
    QW: np.ndarray | None = None
    Qv: np.ndarray | None = None
    q_out: np.ndarray | None = None
    q_out_prev: np.ndarray | None = None
    e_prev: int = -1

    def __post_init__(self) -> None:
        if self.EU is None:
            self.EU = np.zeros_like(self.SU)
        if self.eu is None:
            self.eu = np.zeros_like(self.su)
        n = self.SU.shape[0]
        if self.Wp is None:  # one predictor per child of the selector
            self.Wp = np.zeros((n, self.V.shape[1]))
        for name in ("Cf", "Cs", "B"):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros((n, intrinsic.N_CONTEXTS)))
        if self.beta is None:
            self.beta = np.ones(n)


def _choose(cfg: Config, st: ReferenceState, x: np.ndarray, u: float) -> tuple[int, np.ndarray]:
    """The selector's choice with the uniform u: the paper's 2-layer selector, or with a
    hidden layer (``selector.hidden``)."""
    if st.net is not None:
        return hidden_choose(st.net, x, cfg.selector.policy, u)
    return choose(st.SU, x, cfg.selector.policy, u)


def _update(st: ReferenceState, *args: object) -> float:
    """The selector's update (:func:`selector_update` or :func:`hidden_update`; the
    arguments after the weights)."""
    if st.net is not None:
        return hidden_update(st.net, *args)  # type: ignore[arg-type]
    return selector_update(st.SU, st.su, st.EU, st.eu, *args)  # type: ignore[arg-type]


def _clear_traces(st: ReferenceState) -> None:
    st.EU[:] = 0.0
    st.eu[:] = 0.0
    if st.net is not None:
        st.net.clear_traces()


def hands_back(st: ReferenceState, k: int, rng: np.random.Generator) -> bool:
    """Prolonged control: expert k hands control back with probability beta_k (a uniform
    drawn unless beta_k = 1)."""
    return bool(st.beta[k] >= 1.0 or rng.random() < st.beta[k])


def reinforcement(cfg: Config, R: np.ndarray, k: int, x: np.ndarray,
                  rng: np.random.Generator) -> float:
    """r_k(x): the genome's reinforcer, or, for the last ``experts.useless_reinforcers``
    experts, 0 (``constant``) or a uniform on (-1, 1) drawn now (``random``)."""
    ex = cfg.experts
    if ex.n_experts - ex.useless_reinforcers <= k < ex.n_experts:  # (k >= N: a sub-selector)
        return 0.0 if ex.useless_kind == "constant" else 2.0 * rng.random() - 1.0
    return reinforcer_output(R[k], x)


def child_reward(cfg: Config, st: ReferenceState, k: int, c: int, x: np.ndarray, r: float,
                 s: float) -> float:
    """The selector's childhood reward at a learning step of expert k (before the scale);
    ``c`` is the context of x_t, ``st.c_prev`` that of x_{t-1}."""
    sel, mode = cfg.selector, cfg.selector.child_reward
    if mode == "surprise":
        return s
    if mode == "surprise_positive":
        return max(s, 0.0)
    if mode == "surprise_corrected":
        return intrinsic.surprise_corrected(st.B, k, st.c_prev, s, sel.progress_slow)
    if mode == "prediction_error":
        return intrinsic.prediction_error(st.Wp[k], st.x_prev, r, sel.predictor_lr)
    if mode == "competence_progress":
        return intrinsic.competence_progress(st.Cf, st.Cs, k, st.c_prev, c, r,
                                             cfg.experts.discount, sel.progress_fast,
                                             sel.progress_slow)
    raise ValueError(mode)


def _sense(cfg: Config, floor: Floor, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The retina: the floor's colours (:func:`read_retina`); with sensor noise each input
    flips with that probability (one uniform per input, in input order); then, in a dynamic
    noise region, each sampling point inside it (in point order) reads a fresh draw instead:
    lit with probability ``noise_region_density`` (one uniform), in one colour drawn uniformly
    (a second uniform)."""
    robot, world = cfg.robot, cfg.world
    x = read_retina(floor, robot, float(pose[0]), float(pose[1]), float(pose[2]))
    if robot.sensor_noise > 0:
        for i in range(len(x)):
            if rng.random() < robot.sensor_noise:
                x[i] = 1.0 - x[i]
    if world.noise_region and world.noise_region_mode == "dynamic":
        ahead, lateral = retina_points(robot)
        c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
        for j in range(len(ahead)):
            px = float(pose[0]) + ahead[j] * c - lateral[j] * s
            py = float(pose[1]) + ahead[j] * s + lateral[j] * c
            if in_region(world.noise_region, px, py):
                x[3 * j: 3 * j + 3] = 0.0
                if rng.random() < world.noise_region_density:
                    x[3 * j + int(3.0 * rng.random())] = 1.0
    return x


def _act_and_move(cfg: Config, floor: Floor, st: ReferenceState, y: np.ndarray,
                  sigma: float, rng: np.random.Generator) -> np.ndarray:
    a = y.copy()
    if sigma > 0:
        a = np.array([y[0] + sigma * rng.normal(), y[1] + sigma * rng.normal()])
    a = np.clip(a, 0.0, 1.0)
    turn, dist = motor_command(a, cfg.robot)
    if cfg.robot.motor_noise_turn_deg > 0:
        turn += math.radians(cfg.robot.motor_noise_turn_deg) * rng.normal()
    if cfg.robot.motor_noise_speed > 0:
        dist = min(cfg.robot.max_speed, max(0.0, dist + cfg.robot.motor_noise_speed * rng.normal()))
    x, y_, h = float(st.pose[0]), float(st.pose[1]), float(st.pose[2])
    size, margin = floor.size, cfg.robot.wall_margin
    # the wall's random turn is drawn only when the wall is hit
    u_wall = rng.random() if hits_wall(x, y_, h, turn, dist, size, margin) else 0.0
    st.pose[:] = move(x, y_, h, turn, dist, size, margin, u_wall)[:3]
    return a


def _actor(st: ReferenceState, k: int, x: np.ndarray) -> np.ndarray:
    """Expert k's actor outputs y at x (with its hidden layer when experts.hidden > 0)."""
    return actor_output(st.A[k], x) if st.experts is None else st.experts[k].actor_output(x)


def _acting_expert(st: ReferenceState, k: int, x: np.ndarray,
                   rng: np.random.Generator | None) -> int:
    """The expert that acts for the selector's child k: k itself, or, for a sub-selector
    (k >= N), its softmax choice on x (one uniform; its outputs kept in ``st.q_out``), or in
    adulthood (``rng`` None: frozen, without exploration) the expert of its largest logit."""
    n = st.A.shape[0]
    if k < n:
        return k
    if rng is None:
        return greedy_choice(st.QW[k - n], x)
    e, st.q_out = choose(st.QW[k - n], x, "softmax", rng.random())
    return e


def childhood_step(cfg: Config, floor: Floor, R: np.ndarray, st: ReferenceState, t: int,
                   rng: np.random.Generator) -> tuple[int, float]:
    """One childhood step (model.md#childhood). Returns (the selector's choice, its surprise
    or nan). With sub-selectors (model.md#recursive-hierarchy) the expert that acts is the
    chosen sub-selector's choice; it learns when it acts twice in a row, and the
    sub-selector learns from its own reinforcer when the selector chose it twice in a row."""
    sel, ex = cfg.selector, cfg.experts
    persist = sel.control == "persist"
    lam_a = sel.actor_trace if sel.childhood_traces else 0.0
    lam_v = sel.critic_trace if sel.childhood_traces else 0.0
    x = _sense(cfg, floor, st.pose, rng)  # 1. retina
    c = colour_context(floor, cfg.robot, float(st.pose[0]), float(st.pose[1]),
                       float(st.pose[2]))
    # 1. choose an expert (persist: only when the one in control hands control back)
    decide = not persist or st.k_prev < 0 or hands_back(st, st.k_prev, rng)
    if decide:
        k, out = _choose(cfg, st, x, rng.random())
        st.choices += 1
    else:
        k, out = st.k_prev, st.out_prev
    e = _acting_expert(st, k, x, rng)
    s, r = math.nan, 0.0
    if e == st.e_prev:  # 2. an expert learns only when it acts twice in a row
        r = reinforcement(cfg, R, e, x, rng)
        if st.experts is None:
            s = expert_update(R[e], st.A[e], st.V[e], st.x_prev, x, st.a_prev, st.y_prev,
                              ex.discount, ex.lr_critic, ex.lr_actor, ex.actor_rule, r)
        else:
            s = hidden_expert_update(st.experts[e], st.x_prev, x, st.a_prev, st.y_prev,
                                     ex.discount, ex.lr_critic, ex.lr_actor, ex.actor_rule, r)
    if k != st.k_prev:
        s = math.nan
    else:  # the selector's child k learned: the selector's reward
        n = st.A.shape[0]
        if k >= n:  # a sub-selector, from its own reinforcer (no traces)
            r = reinforcement(cfg, R, k, x, rng)
            s = selector_update(st.QW[k - n], st.Qv[k - n], np.zeros_like(st.QW[k - n]),
                                np.zeros_like(st.Qv[k - n]), st.x_prev, x, st.q_out_prev,
                                st.e_prev, r, False, ex.discount, ex.lr_critic,
                                ex.lr_actor, 0.0, 0.0, "softmax")
        if sel.child_reward != "none":
            reward = sel.child_reward_scale * child_reward(cfg, st, k, c, x, r, s)
            if persist:  # the option's discounted reward
                st.g_ret += st.g_acc * reward
                st.g_acc *= sel.discount
                st.n_learned += 1
            else:
                _update(st, st.x_prev, x, st.out_prev, k,
                                reward, False, sel.discount, sel.lr_critic, sel.lr_actor,
                                lam_a, lam_v, sel.policy, sel.entropy)
    if persist and decide:  # the option of k_prev ends: the selector learns once, from the
        # choice's input to the input its last learning step ended on
        if st.n_learned > 0:
            x_end = x if k == st.k_prev else st.x_prev
            _update(st, st.x_d, x_end, st.out_d, st.k_prev,
                            st.g_ret, False, st.g_acc, sel.lr_critic, sel.lr_actor, lam_a,
                            lam_v, sel.policy, sel.entropy)
        st.x_d, st.out_d, st.g_ret, st.g_acc, st.n_learned = x, out, 0.0, 1.0, 0
    steps = cfg.childhood_steps
    sigma = ex.noise_start + (ex.noise_end - ex.noise_start) * t / steps
    y = _actor(st, e, x)  # 3. act with noise and move
    a = _act_and_move(cfg, floor, st, y, sigma, rng)
    st.x_prev, st.k_prev, st.out_prev, st.a_prev, st.y_prev = x, k, out, a, y
    st.e_prev, st.q_out_prev = e, st.q_out
    st.c_prev = c
    return k, s


def reset_selector(cfg: Config, st: ReferenceState, rng: np.random.Generator) -> None:
    a = cfg.selector.init_weight
    if st.net is not None:  # layer by layer, each in its (units, inputs) order
        for name in ("Wa1", "Wa2", "Wv1", "wv2"):
            w = getattr(st.net, name)
            w[...] = rng.uniform(-a, a, size=w.shape)
    else:
        st.SU[:] = rng.uniform(-a, a, size=st.SU.shape)
        st.su[:] = rng.uniform(-a, a, size=st.su.shape)
    _clear_traces(st)


def start_task(cfg: Config, floor: Floor, task: Task, st: ReferenceState,
               rng: np.random.Generator) -> None:
    """New selector weights, robot at the task's start pose, first reading (model.md#adulthood)."""
    reset_selector(cfg, st, rng)
    st.pose[:] = (task.start[0], task.start[1], math.radians(task.heading) % (2 * math.pi))
    st.x_prev = _sense(cfg, floor, st.pose, rng)
    st.k_prev = -1
    st.since = 0
    st.decide = True


def _arrive(cfg: Config, task: Task, st: ReferenceState) -> tuple[bool, bool]:
    """After an adult move: (reached the target, timed out). Either puts the robot back at
    the task's start pose; a timeout (assumption: ``lifetime.adult_timeout`` steps without a
    success) is a jump nothing is learned from."""
    timeout = cfg.lifetime.adult_timeout
    done = math.dist(st.pose[:2], task.target) <= cfg.world.target_radius
    st.since += 1
    cut = not done and timeout > 0 and st.since >= timeout
    if done or cut:  # (reward,) then back to the start pose
        st.since = 0
        st.pose[:] = (task.start[0], task.start[1], math.radians(task.heading) % (2 * math.pi))
    return done, cut


def adulthood_step(cfg: Config, floor: Floor, task: Task, st: ReferenceState,
                   rng: np.random.Generator) -> tuple[int, bool]:
    """One adult step on ``task`` (model.md#adulthood); ``st.x_prev`` holds the current reading.
    After a success, or (assumption) ``lifetime.adult_timeout`` steps without one, the robot
    is put back at the start; a timeout's jump is not learned from. Returns (chosen expert,
    reached the target)."""
    sel = cfg.selector
    x = st.x_prev
    if sel.control == "persist":
        return _persist_adult_step(cfg, floor, task, st, rng)
    k, out = _choose(cfg, st, x, rng.random())
    st.choices += 1
    y = _actor(st, _acting_expert(st, k, x, None), x)  # frozen expert, no noise
    _act_and_move(cfg, floor, st, y, 0.0, rng)
    done, cut = _arrive(cfg, task, st)
    x_next = _sense(cfg, floor, st.pose, rng)
    if (not cfg.lifetime.adult_requires_repeat or k == st.k_prev) and not cut:
        _update(st, x, x_next, out, k,
                        sel.adult_reward if done else 0.0, done, sel.discount, sel.lr_critic,
                        sel.lr_actor, sel.actor_trace, sel.critic_trace, sel.policy, sel.entropy)
    if done or cut:
        _clear_traces(st)
    st.k_prev = -1 if done or cut else k
    st.x_prev = x_next
    return k, done


def _persist_adult_step(cfg: Config, floor: Floor, task: Task, st: ReferenceState,
                        rng: np.random.Generator) -> tuple[int, bool]:
    """:func:`adulthood_step` with prolonged control (docs/model.md#prolonged-control): the
    selector chooses only when control has come back to it, and learns once per choice, when
    control comes back (drawn after x' is sensed) or the episode ends, from the choice's
    input x_d to x': delta = G + gamma^tau V(x') - V(x_d), G the discounted reward since the
    choice, traces decayed by gamma^tau lambda; nothing across a timeout's jump."""
    sel = cfg.selector
    x = st.x_prev
    if st.decide:
        k, out = _choose(cfg, st, x, rng.random())
        st.x_d, st.out_d, st.g_ret, st.g_acc = x, out, 0.0, 1.0
        st.choices += 1
    else:
        k = st.k_prev
    y = _actor(st, _acting_expert(st, k, x, None), x)
    _act_and_move(cfg, floor, st, y, 0.0, rng)
    done, cut = _arrive(cfg, task, st)
    x_next = _sense(cfg, floor, st.pose, rng)
    st.g_ret += st.g_acc * (sel.adult_reward if done else 0.0)
    st.g_acc *= sel.discount
    st.decide = cut or done or hands_back(st, k, rng)
    if st.decide and not cut:
        _update(st, st.x_d, x_next, st.out_d, k, st.g_ret,
                        done, st.g_acc, sel.lr_critic, sel.lr_actor, sel.actor_trace,
                        sel.critic_trace, sel.policy, sel.entropy)
    if done or cut:
        _clear_traces(st)
    st.k_prev = -1 if done or cut else k
    st.x_prev = x_next
    return k, done


def flat_task(cfg: Config, floor: Floor, task: Task, ti: int, st: ReferenceState,
              rng: np.random.Generator, rows: list) -> int:
    """The learning-only baseline (``lifetime.controller = flat``) on one task: expert 0's
    actor and evaluator get new weights U[-a, a] (input by input, turn then speed; then the
    evaluator; the speed bias shifted by ``experts.init_speed_bias``) and learn the task from
    the extrinsic reward: act with the childhood's noise schedule over the task's steps,
    move, reward, sense, learn (discount 0 after a success, no learning across a timeout's
    jump). Appends one trace row per step; returns the successes in the fitness window."""
    ex, lt = cfg.experts, cfg.lifetime
    a0 = ex.init_weight
    d = st.A.shape[2]
    for i in range(d):
        st.A[0, 0, i] = rng.uniform(-a0, a0)
        st.A[0, 1, i] = rng.uniform(-a0, a0)
    st.V[0] = rng.uniform(-a0, a0, size=d)
    st.A[0, 1, -1] += ex.init_speed_bias
    st.pose[:] = (task.start[0], task.start[1], math.radians(task.heading) % (2 * math.pi))
    x = _sense(cfg, floor, st.pose, rng)
    steps, window = lt.adulthood_steps_per_task, lt.adulthood_steps_per_task - lt.fitness_window
    st.since = total = in_window = 0
    for t in range(steps):
        pose = st.pose.copy()
        sigma = ex.noise_start + (ex.noise_end - ex.noise_start) * t / steps
        y = actor_output(st.A[0], x)
        a = _act_and_move(cfg, floor, st, y, sigma, rng)
        rows.append((ti, t, pose[0], pose[1], pose[2], 0, math.nan, total))
        done, cut = _arrive(cfg, task, st)
        x_next = _sense(cfg, floor, st.pose, rng)
        if not cut:
            expert_update(None, st.A[0], st.V[0], x, x_next, a, y, 0.0 if done else ex.discount,
                          ex.lr_critic, ex.lr_actor, ex.actor_rule,
                          cfg.selector.adult_reward if done else 0.0)
        total += done
        in_window += done and t >= window
        x = x_next
    return in_window


def reference_lifetime(cfg: Config, genome: np.ndarray, seed: int,
                       actors: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """A whole life with the reference rules, recording every step like the kernel's trace
    with ``trace_every=1`` (columns of :data:`evoimrl.lifetime.kernels.T_COLUMNS`).
    ``actors`` (N, 2, D) replace the drawn initial actors, as in ``run_lifetime``."""
    from evoimrl.genomes import genome_parts, realise, termination
    from evoimrl.lifetime.run import as_generator, initial_state
    from evoimrl.world.world import build_world

    world = build_world(cfg.world, cfg.robot)
    cfg, genome = realise(cfg, genome)  # the experts that live (experts.max_experts)
    beta = termination(cfg, genome)
    genome, evolved_actors, given_selectors = genome_parts(cfg, genome)
    rng = as_generator(seed)
    init = initial_state(cfg, rng)
    if evolved_actors is not None:
        init.A[:] = evolved_actors
    if actors is not None:
        if cfg.experts.hidden > 0:
            raise ValueError("actors: given 2-layer actors need experts.hidden = 0")
        init.A[:] = actors
    st = ReferenceState(pose=init.pose.copy(), A=init.A.copy(), V=init.V.copy(),
                        SU=init.SU.copy(), su=init.su.copy(), beta=beta,
                        net=None if init.hidden is None else HiddenSelector(
                            **{k: v.copy() for k, v in init.hidden.items()}),
                        experts=None if init.expert_layers is None else [
                            HiddenExpert(**{k: v[j].copy() for k, v in
                                            init.expert_layers.items()})
                            for j in range(cfg.experts.n_experts)])
    g, n, d = cfg.selector.sub_selectors, cfg.experts.n_experts, cfg.robot.n_inputs + 1
    st.QW, st.Qv = np.zeros((g, n, d)), np.zeros((g, d))
    rows = []
    for t in range(cfg.childhood_steps):
        pose = st.pose.copy()
        k, s = childhood_step(cfg, world.floor, genome, st, t, rng)
        rows.append((-1, t, pose[0], pose[1], pose[2], k, s, 0))
    child_A, child_V = st.A.copy(), st.V.copy()
    child_layers = None if st.experts is None else {
        k: np.array([getattr(e, k) for e in st.experts]) for k in ("Wa1", "Wa2", "Wv1", "wv2")}
    decisions = np.zeros((len(world.tasks) + 1, 2))  # per task, then childhood: (choices,
    # returns to the start), as the kernel's Lane.decisions
    decisions[-1, 0] = st.choices
    window = cfg.lifetime.adulthood_steps_per_task - cfg.lifetime.fitness_window
    successes, selectors = [], []
    for ti, task in enumerate(world.tasks):
        if cfg.lifetime.controller == "flat":
            successes.append(flat_task(cfg, world.floor, task, ti, st, rng, rows))
            selectors.append(np.concatenate([st.SU, st.su[None, :]]))
            continue
        start_task(cfg, world.floor, task, st, rng)
        if given_selectors is not None:  # the evolved actor of this task's selector
            st.SU[:] = given_selectors[ti]
        total = in_window = 0
        st.choices = 0
        for t in range(cfg.lifetime.adulthood_steps_per_task):
            pose = st.pose.copy()
            k, done = adulthood_step(cfg, world.floor, task, st, rng)
            rows.append((ti, t, pose[0], pose[1], pose[2], k, math.nan, total))
            total += done
            in_window += done and t >= window
            decisions[ti, 1] += st.since == 0  # back at the start
        decisions[ti, 0] = st.choices
        successes.append(in_window)
        selectors.append(np.concatenate([st.SU, st.su[None, :]]))
    return {"trace": np.array(rows, dtype=np.float64), "actors": child_A,
            "final_actors": st.A.copy(), "final_evaluators": st.V.copy(),
            "evaluators": child_V, "selector": st.SU.copy(),
            "selectors": np.array(selectors),  # (T, N + 1, D): actor rows, evaluator row
            "selector_layers": None if st.net is None else {
                k: getattr(st.net, k).copy() for k in ("Wa1", "Wa2", "Wv1", "wv2")},
            "decisions": decisions, "expert_layers": child_layers,
            "sub_selectors": None if g == 0 else {"W": st.QW.copy(), "v": st.Qv.copy()},
            "successes": np.array(successes, dtype=np.int64)}
