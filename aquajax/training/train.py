"""The batched trainer (paper Algorithm 1): environments, a learner and the stopping rule.

``make_train(static)`` returns pure functions over a **batch of R runs**: run r has its own
table, fed by ``static.n_envs`` parallel environments, and its own numeric hyperparameters
(every leaf of ``TrainParams`` has a leading run axis R), so seeds x hyperparameter points
are one compilation:

    init, run_chunk, train = make_train(static)
    state, logs = jax.jit(train)(keys, params)          # keys (R,), params leaves (R, ...)
    q = tables(state)                                   # (R, S, A)

The trainer joins three rooms: the environment (:mod:`aquajax.sim.env`: one transition and the
episode end), the learner (:mod:`aquajax.learners`, chosen by ``static.learner``: what to
do with one transition) and the stopping rule. Training proceeds in chunks of
``static.chunk`` episodes (``lax.scan`` over episodes, inside a ``lax.while_loop`` over
steps), so that a Python loop (:func:`aquajax.training.runner.fit`) can report progress, checkpoint
and place runs on devices or processes between jitted chunks.

**Grids per run**: ``TrainParams.grid`` gives each run its own (dw, dt, w_min, bins) on a
table padded to ``static.n_states`` rows, so that runs of different resolutions train in one
call; a run's result does not depend on the padding.

Semantics:

- **Episodes** start at the stocking weight on step 0 and end when the environment says so
  (:func:`aquajax.sim.env.episode_over`: the culture period for ``episode_end="fixed"``; the
  authors' harvest on the last time and weight bin, or the ``max_steps`` cap, for
  ``"last_bins"``); a terminated step does not bootstrap, a truncated one does. Finished envs
  idle, masked, until every env of the batch is done.
- **Exploration**: one uniform draw per decision, all draws of an episode drawn at once from
  ``fold_in(run_key, episode)``; see :func:`qlearning.explore_or`. A learner with draws of its
  own (``Learner.draws`` > 0) gets them from another fold of the run key
  (:func:`learner_draws`), so its exploration draws are Q-learning's.
- **Several envs per run** share their run's table (the learner says how their updates
  combine). With ``per_env_systems`` every env steps on its own system
  (``TrainParams.envs``, e.g. disturbed cages drawn once per run).
- **Stopping rule** (Algorithm 1): after every episode the greedy policy is compared with
  the one after the previous episode; a run stops once it has been unchanged for
  ``stop_patience`` consecutive episodes (0: never stop early), or after ``episodes``
  episodes. A stopped run's table is frozen and its ``episode`` count is the number of
  episodes it trained.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from aquajax import learners
from aquajax.evaluation import evaluate
from aquajax.learners import AgentParams, Transition, Written
from aquajax.sim import env
from aquajax.tabular import discretise, kernels, qlearning, table
from aquajax.tabular.discretise import Discretiser

Array = jax.Array

EPISODE_ENDS = env.EPISODE_ENDS
# What the stopping rule compares between consecutive episodes:
#   table: the greedy action of every state (Algorithm 1 read literally)
#   plan : the greedy feeding plan, i.e. the actions of a greedy rollout over the culture period
STOP_ON = ("table", "plan")


class TrainStatic(NamedTuple):
    """Shape- and loop-setting configuration (hashable; closed over by jit)."""

    env: env.EnvConfig
    grid: Discretiser  # every run's grid, unless TrainParams.grid gives each run its own
    # The settings a configuration gives (aquajax.config.resolve: the schema holds their defaults)
    n_envs: int  # parallel envs feeding one table (train.envs_per_run)
    episodes: int  # maximum training episodes per run
    chunk: int  # episodes per jitted chunk
    episode_end: str  # the env's episode end: "fixed" culture period or the authors' "last_bins"
    max_steps: int  # steps per episode (the horizon for "fixed"; the cap for "last_bins")
    stop_on: str  # what the stopping rule compares: STOP_ON
    per_env_systems: bool  # envs step on TrainParams.envs (training under disturbance, train.disturbance)
    learner: str  # aquajax.learners.NAMES
    learner_options: tuple  # (name, value) pairs of the learner's static settings, e.g. (("planning_steps", 5),)
    # What callers set for themselves
    record_policy_changes: bool = True  # keep the per-episode policy change count (aquajax-bench: off)
    n_states: int = 0  # table rows per run; 0: grid.n_states (a padded batch: its largest run grid's)


class TrainParams(NamedTuple):
    env: env.EnvParams  # leaves (R, ...): each run's nominal system (evaluation, stopping plan)
    agent: AgentParams
    envs: env.EnvParams | None = None  # leaves (R, E, ...): each env's own (disturbed) system, or None
    grid: discretise.GridParams | None = None  # leaves (R,): each run's own grid, or None (static.grid)
    q0: Array | None = None  # (R, S, A): each run's initial table (agent.q_init_from), or None (agent.q_init)


class TrainState(NamedTuple):
    """Training state of a batch of R runs, carried between chunks."""

    learner: NamedTuple  # the learner's tables, leaves (S, R, ...); .q (S, R, A) (aquajax.learners.base)
    policy: Array  # int32, what the stopping rule remembers (see stop_memory), (S, R) or (H, R)
    unchanged: Array  # (R,), int32, consecutive episodes without a policy change
    episode: Array  # (R,), int32, episodes trained
    stopped: Array  # (R,), bool, stopping rule met or episode budget spent
    key: Array  # (R, ...), each run's PRNG key


class EpisodeLog(NamedTuple):
    policy_changes: Array  # (R,), int32, states (or plan days) whose greedy action changed (-1 once stopped)
    final_weight: Array  # (R,), g, mean final weight of each run's envs
    env_steps: Array  # (R,), int32, env steps the run learnt from in the episode


def run_axes(state: TrainState) -> TrainState:
    """The run axis of every leaf of ``state`` (a pytree prefix): second for per-state arrays."""
    return TrainState(learner=1, policy=1, unchanged=0, episode=0, stopped=0, key=0)


def table_states(static: TrainStatic) -> int:
    """Rows S of each run's table: ``static.n_states`` if set, else the grid's states."""
    return static.n_states or static.grid.n_states


def episode_config(static: TrainStatic) -> env.EnvConfig:
    """The environment the trainer steps: ``static.env`` with the training episode's end."""
    return env.with_episode_end(static.env, static.episode_end, static.max_steps)


def learner_shape(static: TrainStatic) -> learners.Shape:
    """The shape the learner of ``static`` is built for."""
    return learners.Shape(n_states=table_states(static), n_actions=static.env.n_actions, n_envs=static.n_envs)


def make_learner(static: TrainStatic) -> learners.Learner:
    """The learner of ``static`` (``static.learner`` with ``static.learner_options``)."""
    return learners.make(static.learner, learner_shape(static), static.learner_options)


def stop_memory(static: TrainStatic) -> str:
    """What :attr:`TrainState.policy` holds for the stopping rule of ``static``.

    - ``"incremental"`` (one env, ``stop_on="table"``, a learner that writes one row per run a
      step): (S, R), for each state ``(e + 1) * A + g`` where e is the last episode whose
      updates touched it and g its greedy action when that episode began. Only the row written
      at a step can change its greedy action (the learner says which,
      :class:`aquajax.learners.Written`), so the episode's count of changed states is kept
      step by step.
    - ``"table"`` (several envs, whose writes to one row can coincide, or a learner that writes
      several rows a step, ``Learner.writes_once`` False): (S, R), the greedy action of every
      state, compared in full after every episode.
    - ``"plan"``: (H, R), the greedy feeding plan over the culture period.
    """
    if static.stop_on == "plan":
        return "plan"
    return "incremental" if static.n_envs == 1 and make_learner(static).writes_once else "table"


def check_static(static: TrainStatic) -> None:
    """Raise ValueError (one line) on unusable static settings, before compiling."""
    if static.learner not in learners.NAMES + learners.DEEP:
        raise ValueError(f"unknown learner {static.learner!r}; allowed: {list(learners.NAMES + learners.DEEP)}")
    if static.stop_on not in STOP_ON:
        raise ValueError(f"unknown train.stop_on {static.stop_on!r}; allowed: {list(STOP_ON)}")
    keys = {"n_envs": "train.envs_per_run", "episodes": "train.episodes", "chunk": "train.chunk",
            "max_steps": "train.max_steps"}
    for name, key in keys.items():
        value = getattr(static, name)
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{key}={value!r} must be an integer >= 1")
    if not (isinstance(static.n_states, int) and static.n_states >= 0):
        raise ValueError(f"n_states={static.n_states!r} must be an integer >= 0 (0: the grid's)")
    env.check_episode_end(static.episode_end, static.max_steps, static.env.horizon, prefix="train.")
    env.check_config(episode_config(static))
    if (static.episodes + 1) * static.env.n_actions >= 2**31:
        raise ValueError(f"train.episodes={static.episodes} x {static.env.n_actions} actions exceed the "
                         "stopping rule's int32 memory; train fewer episodes per run")
    if static.learner not in learners.DEEP:  # a deep learner's settings: aquajax.experiment.deeprun.check
        make_learner(static)  # its static settings (learner.*), checked by the learner


def check_agent(agent: AgentParams, learner: str = "q_learning") -> None:
    """Raise ValueError (one line, naming the value) on out-of-range hyperparameters (``learner``:
    whose declared ranges its per-run settings keep)."""
    learners.check_params(agent, learners.settings(learner))


def episode_draws(key: Array, episode: Array, n_steps: int, n_envs: int) -> Array:
    """The uniform draws of one run's episode, (n_steps, n_envs)."""
    return jax.random.uniform(jax.random.fold_in(key, episode), (n_steps, n_envs))


# The fold of a run's key that the learner's own draws come from; the exploration folds the key
# with episode numbers, which stay below 2**31 / A (check_static), so never with this one.
LEARNER_FOLD = 2**31 - 1


def learner_draws(key: Array, episode: Array, n_steps: int, n_envs: int, n_draws: int) -> Array:
    """The learner's own uniform draws of one run's episode, (n_steps, n_envs, n_draws), from
    ``fold_in(fold_in(key, LEARNER_FOLD), episode)``."""
    own = jax.random.fold_in(jax.random.fold_in(key, LEARNER_FOLD), episode)
    return jax.random.uniform(own, (n_steps, n_envs, n_draws))


def tables(state: TrainState) -> Array:
    """The Q-tables of a batch as (R, S, A) (padded rows included)."""
    return table.per_run(state.learner.q)


def converged(unchanged: Array, patience: Array) -> Array:
    """Whether the stopping rule has been met: ``patience`` > 0 unchanged episodes in a row."""
    return (patience > 0) & (unchanged >= patience)


def stopping_rule(state: TrainState, changes: Array, patience: Array, max_episodes: int):
    """Algorithm 1's stopping rule after an episode with ``changes`` (R,) changed greedy actions.

    A run that has not stopped counts the episode, and its run of unchanged episodes
    grows by one or restarts at 0; it stops once :func:`converged` or after
    ``max_episodes``. Returns (unchanged, episode, stopped), each (R,).
    """
    learning = ~state.stopped
    unchanged = jnp.where(learning, jnp.where(changes == 0, state.unchanged + 1, 0), state.unchanged)
    episode = state.episode + learning.astype(jnp.int32)
    stopped = state.stopped | converged(unchanged, patience) | (episode >= max_episodes)
    return unchanged, episode, stopped


def track_greedy(memory: Array, written: Written, stamp: Array, n_actions: int) -> tuple[Array, Array]:
    """Update the incremental stopping rule's memory (flat (S * R,)) for one write per run.

    ``stamp`` (R,) = (episode + 1) * A. A state first touched in this episode remembers
    ``written.before`` as the action it began the episode with. Returns the memory and, per
    run, the change (-1, 0 or +1) in the number of states whose greedy action differs from
    the one they began the episode with.
    """
    packed = table.gather(memory, written.s)
    # packed = stamp + action >= 0: lax's truncating div and rem are // and % there, without the
    # sign corrections that made each one more kernel of the step (tests/test_kernels.py)
    a = jnp.int32(n_actions)
    episode_of = jax.lax.div(packed, jnp.broadcast_to(a, packed.shape))
    fresh = episode_of != jax.lax.div(stamp, jnp.broadcast_to(a, stamp.shape))
    began = jnp.where(fresh, written.before, packed - episode_of * a)
    changed = (written.after != began).astype(jnp.int32) - (written.before != began).astype(jnp.int32)
    return table.scatter(memory, written.s, stamp + began), changed


class _Core(NamedTuple):
    """What the trainer's functions close over (all static)."""

    static: TrainStatic
    cfg: env.EnvConfig  # the environment with the training episode's end
    learner: learners.Learner
    memory: str  # stop_memory(static)


class _StepCarry(NamedTuple):
    t: Array  # (), int32, step of the episode
    s: Array  # (E, R), int32, each env's state
    w: Array  # (E, R), g
    active: Array  # (E, R), bool, env still inside its episode
    learner: NamedTuple  # the learner's state
    cursor: NamedTuple  # the learner's cursor over the envs' current states
    memory: Array | None  # (S * R,), the incremental stopping rule's memory, else None
    changes: Array  # (R,), int32, greedy actions changed so far this episode (incremental rule)
    steps: Array  # (R,), int32, env steps learnt from so far this episode


class _Episode(NamedTuple):
    """What every step of one episode reads."""

    series: env.EnvParams  # the envs' systems, time-major (env.time_major)
    grid: discretise.GridParams
    draws: Array  # (steps, E, R) uniform draws
    own_draws: Array | None  # (steps, E, R, Learner.draws) the learner's uniform draws, or None
    p_greedy: Array  # (R,)
    learning: Array  # (R,), bool, run not stopped
    stamp: Array  # (R,), int32, the incremental memory's stamp of this episode
    agent: AgentParams
    env_index: Array  # (E * R,), int32, arange: made once an episode, outside the step's loop


def _grid(core: _Core, params: TrainParams, n_runs: int) -> discretise.GridParams:
    return discretise.as_params(core.static.grid, n_runs) if params.grid is None else params.grid


def _systems(core: _Core, params: TrainParams, grid) -> env.EnvParams:
    """The envs' systems, time-major, with the harvest rule of each run's grid."""
    systems = params.envs if core.static.per_env_systems else params.env
    if core.cfg.episode_end == "last_bins":
        systems = env.with_harvest(systems, discretise.harvest(grid))
    return env.time_major(systems)


def _env_step(core: _Core, w: Array, t: Array, action: Array, systems: env.EnvParams):
    """env.step of every env (E, R) on step ``t`` of ``systems`` (leaves (R, ...) or (R, E, ...))."""
    window = env.window(systems, t, time_axis=0)
    state_axes = env.EnvState(w=0, t=None, feed=0)
    one_run = jax.vmap(lambda s, a, p: env.step(None, s, a, p, core.cfg),
                       in_axes=(state_axes, 0, env.batch_axes(window, 0)))
    every_env = jax.vmap(one_run, in_axes=(state_axes, 0, env.batch_axes(window, 1 if core.static.per_env_systems
                                                                          else None)))
    return every_env(env.EnvState(w=w, t=t, feed=jnp.zeros_like(w)), action, window)


def _step(core: _Core, ep: _Episode, c: _StepCarry) -> _StepCarry:
    """One decision of every env: act, step the system, learn from the transition."""
    action = core.learner.act(c.learner, c.cursor, ep.draws[c.t], ep.p_greedy)
    _, nxt, r, done, info = _env_step(core, c.w, c.t, action, ep.series)
    once = kernels.once_per_step(core.static.n_envs)
    # The step reads and updates ``active`` also in a "fixed" episode, where it is constant: without
    # them XLA:CPU fused the step so that a tank run's table depended on the number of runs beside it
    # (tests/test_batch_independence.py).
    # The next weight is materialised for every step (kernels.computed_once): XLA:CPU would fuse the
    # growth model (exactmath's exp and log, a few dozen elementwise operations each) into every
    # kernel that reads the next weight or state, and compute it four or five times a step. The
    # reward and the episode end keep reading the env step's own expression (one more copy where
    # they read the next weight), as before: the fusion they compute it in may round it one ulp
    # apart from the materialised one, and the results stay those of earlier versions bit for bit.
    w_next = kernels.next_weight_once(core.static.n_envs, ep.env_index)(nxt.w)
    s_next = once(discretise.state_index(w_next, nxt.t, ep.grid))
    r = once(r)
    transition = Transition(s=c.s, a=action, r=r, discount=jnp.where(info.terminated, 0.0, ep.agent.gamma),
                            s_next=s_next, u=None if ep.own_draws is None else ep.own_draws[c.t],
                            p_greedy=ep.p_greedy)
    learn = c.active & ep.learning
    state, cursor, written = core.learner.update(c.learner, c.cursor, transition, ep.agent, learn)
    memory, changes = c.memory, c.changes
    if core.memory == "incremental":
        memory, changed = track_greedy(c.memory, written, ep.stamp, core.cfg.n_actions)
        changes = changes + changed
    return _StepCarry(t=c.t + 1, s=s_next, w=jnp.where(c.active, w_next, c.w), active=c.active & ~done,
                      learner=state, cursor=cursor, memory=memory, changes=changes,
                      steps=c.steps + jnp.sum(learn, axis=0, dtype=jnp.int32))


def _remembered(core: _Core, learner_state, params: TrainParams) -> Array:
    """The stopping rule's memory at the end of an episode (stop_memory)."""
    policy = core.learner.greedy(learner_state)  # (S, R)
    if core.memory != "plan":
        return policy
    rollout = jax.vmap(evaluate.policy_rollout, in_axes=(1, 0, None, 0))
    return rollout(policy, params.env, core.static.env, _grid(core, params, policy.shape[1])).action.T


def _start(core: _Core, state: TrainState, params: TrainParams, ep: _Episode) -> _StepCarry:
    """Every env stocked at its w0 on step 0."""
    static, n_runs = core.static, state.episode.shape[0]
    if static.per_env_systems:
        w0 = params.envs.w0.T.astype(jnp.float32)  # (R, E) -> (E, R)
    else:
        w0 = jnp.broadcast_to(params.env.w0, (static.n_envs, n_runs)).astype(jnp.float32)
    s0 = discretise.state_index(w0, jnp.int32(0), ep.grid)
    zeros = jnp.zeros((n_runs,), jnp.int32)
    return _StepCarry(t=jnp.zeros((), jnp.int32), s=s0, w=w0, active=jnp.ones(w0.shape, bool),
                      learner=state.learner, cursor=core.learner.start(state.learner, s0),
                      memory=state.policy.reshape(-1) if core.memory == "incremental" else None,
                      changes=zeros, steps=zeros)


def _draws(core: _Core, state: TrainState) -> tuple[Array, Array | None]:
    """An episode's exploration draws (steps, E, R) and the learner's own (steps, E, R, draws) or None."""
    static, n_own = core.static, core.learner.draws
    draws = jax.vmap(lambda k, i: episode_draws(k, i, static.max_steps, static.n_envs))(state.key, state.episode)
    if not n_own:
        return jnp.transpose(draws, (1, 2, 0)), None
    own = jax.vmap(lambda k, i: learner_draws(k, i, static.max_steps, static.n_envs, n_own))(state.key, state.episode)
    return jnp.transpose(draws, (1, 2, 0)), jnp.transpose(own, (1, 2, 0, 3))


def _episode(core: _Core, state: TrainState, params: TrainParams, series: env.EnvParams):
    """One episode of every run on ``series`` (:func:`_systems`), then the stopping rule."""
    static, a, n_runs = core.static, params.agent, state.episode.shape[0]
    grid = _grid(core, params, n_runs)
    draws, own = _draws(core, state)
    ep = _Episode(series=series, grid=grid, draws=draws, own_draws=own,
                  p_greedy=qlearning.greedy_probability(state.episode.astype(jnp.float32), a.eps0, a.t_eps),
                  learning=~state.stopped, stamp=(state.episode + 1) * static.env.n_actions, agent=a,
                  env_index=jnp.arange(static.n_envs * n_runs))
    # The episode ends once every env of every run is done ("fixed": all of them after max_steps).
    if core.cfg.episode_end == "fixed":
        going = lambda c: c.t < static.max_steps  # noqa: E731
    else:
        going = lambda c: (c.t < static.max_steps) & jnp.any(c.active)  # noqa: E731
    end = jax.lax.while_loop(going, lambda c: _step(core, ep, c), _start(core, state, params, ep))
    if core.memory == "incremental":
        policy, changes = end.memory.reshape(state.policy.shape), end.changes
    else:
        policy = _remembered(core, end.learner, params)
        changes = jnp.sum(policy != state.policy, axis=0).astype(jnp.int32)
    unchanged, episode_count, stopped = stopping_rule(state, changes, a.stop_patience, static.episodes)
    new_state = TrainState(learner=end.learner, policy=jnp.where(ep.learning, policy, state.policy),
                           unchanged=unchanged, episode=episode_count, stopped=stopped, key=state.key)
    logged = jnp.where(ep.learning, changes, -1) if static.record_policy_changes else jnp.zeros_like(changes)
    return new_state, EpisodeLog(policy_changes=logged, final_weight=jnp.mean(end.w, axis=0), env_steps=end.steps)


def initial_tables(static: TrainStatic, params: TrainParams) -> Array:
    """The tables (S, R, A) training starts from: ``params.q0`` where given (a warm start), else
    ``agent.q_init`` everywhere plus ``agent.q_init_max_feed`` on the largest-feeding actions."""
    if params.q0 is not None:
        return jnp.moveaxis(params.q0, 0, 1)
    a = params.agent
    return table.init(table_states(static), static.env.n_actions, env.max_feed_actions(static.env), a.q_init,
                      a.q_init_max_feed)


def _init(core: _Core, keys: Array, params: TrainParams) -> TrainState:
    learner_state = core.learner.init(initial_tables(core.static, params))
    n_runs = keys.shape[0]
    policy = (jnp.zeros((table_states(core.static), n_runs), jnp.int32) if core.memory == "incremental"
              else _remembered(core, learner_state, params))
    zeros = jnp.zeros((n_runs,), jnp.int32)
    return TrainState(learner=learner_state, policy=policy, unchanged=zeros, episode=zeros,
                      stopped=jnp.zeros((n_runs,), bool), key=keys)


def make_train(static: TrainStatic):
    """Build the batched ``init``, ``run_chunk`` and ``train`` functions for ``static``.

    Returns:
      init(keys, params) -> TrainState
      run_chunk(state, params) -> (TrainState, EpisodeLog with leaves (chunk, R))
      train(keys, params) -> (TrainState, EpisodeLog with leaves (episodes rounded up to chunks, R))
    """
    check_static(static)
    core = _Core(static=static, cfg=episode_config(static), learner=make_learner(static), memory=stop_memory(static))

    def init(keys: Array, params: TrainParams) -> TrainState:
        return _init(core, keys, params)

    def run_chunk(state: TrainState, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        series = _systems(core, params, _grid(core, params, state.episode.shape[0]))
        return jax.lax.scan(lambda s, _: _episode(core, s, params, series), state, None, length=static.chunk)

    def train(keys: Array, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        n_chunks = -(-static.episodes // static.chunk)
        state, logs = jax.lax.scan(lambda s, _: run_chunk(s, params), init(keys, params), None, length=n_chunks)
        return state, jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), logs)

    return init, run_chunk, train
