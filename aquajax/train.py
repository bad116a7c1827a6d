"""Batched tabular Q-learning trainer (paper Algorithm 1).

``make_train(static)`` returns pure functions over a **batch of runs**: run r
has its own Q-table fed by ``static.n_envs`` parallel environments, and its own
numeric hyperparameters (every leaf of ``TrainParams`` has a leading run axis
R), so seeds x hyperparameter points are one compilation:

    init, run_chunk, train = make_train(static)
    state, logs = jax.jit(train)(keys, params)          # keys (R,), params leaves (R, ...)
    q = tables(state)                                   # (R, S, A)

Training proceeds in chunks of ``static.chunk`` episodes (``lax.scan`` over
episodes, and inside a ``lax.while_loop`` over steps), so that a Python loop
(:func:`fit`) can report progress and checkpoint between jitted chunks without
host callbacks in the hot loop; :func:`fit` splits the runs of a chunk over
all local devices (both cores of a CPU, see ``aquajax.devices``).

The tables of all runs live in one (S, R, A) array (:mod:`aquajax.table`). With
one env per run the state also holds each run's greedy table (S, R), the greedy
action of every state, kept exact by rescanning the one row a step writes, after
the write. So a step reads one whole row of each run's table: the bootstrap's
max is the next state's entry at its greedy action, and the next greedy action
is the table's (or the rescan's, if the run stays in its state). (Measured
pinned to one core, 512 tank runs: 7.3e6 env-steps/s against 5.5e6 with the
next state's row read and reduced as well.) The step carries only the greedy
action, never a row: XLA fuses the step's per-run arithmetic into each (R, A)
select that patches a carried row, once per action (in a trace of 1024 tank
runs, 50-110 us per such select in a 450 us step). The stopping rule's count of
changed greedy actions is kept step by step (:func:`stop_memory`).

**Grids per run**: ``TrainParams.grid`` gives each run its own (dw, dt, w_min,
bins) on a table padded to ``static.n_states`` rows, so that runs of different
resolutions train in one call; a run's result does not depend on the padding.

Semantics:

- **Episodes** start at the stocking weight on step 0 and last ``max_steps``
  steps. With ``episode_end="fixed"`` the episode is the culture period and its
  last transition is terminal (no bootstrap). With ``"last_bins"`` (the authors'
  code) an env's episode ends when it reaches the last time bin and the last
  weight bin (terminal), or at the ``max_steps`` cap (truncated: bootstraps);
  finished envs idle, masked, until every env of the batch is done.
- **Exploration**: one uniform draw per decision, all draws of an episode
  drawn at once from ``fold_in(run_key, episode)``; see
  :func:`qlearning.epsilon_greedy`.
- **Several envs per run**: all envs act on the same table; the step's update
  to an entry (s, a) visited by k envs is alpha times the mean of their k TD
  errors, all computed from the table before the step. With one env this is
  exactly the paper's sequential update. (The count k uses a scratch table as
  large as the Q-tables, allocated only when ``n_envs > 1``; see
  :func:`table.scatter_mean`.) With
  ``per_env_systems`` every env steps on its own system (``TrainParams.envs``,
  e.g. disturbed cages drawn once per run): one table learns from many cages.
- **Stopping rule** (Algorithm 1): after every episode the greedy policy is
  compared with the one after the previous episode; a run stops once it has
  been unchanged for ``stop_patience`` consecutive episodes (0: never stop
  early), or after ``episodes`` episodes. A stopped run's table is frozen and
  its ``episode`` count is the number of episodes it trained.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from aquajax import checkpoint as ckpt
from aquajax import discretise, env, evaluate, qlearning, table
from aquajax.discretise import Discretiser

Array = jax.Array
log = logging.getLogger(__name__)

EPISODE_ENDS = ("fixed", "last_bins")
# What the stopping rule compares between consecutive episodes:
#   table: the greedy action of every state (Algorithm 1 read literally)
#   plan : the greedy feeding plan, i.e. the actions of a greedy rollout over the culture period
STOP_ON = ("table", "plan")
# From this many actions on, a step reads the rescanned row's greedy action back from the greedy
# table it has just written, instead of using the rescan's result directly: XLA:CPU fuses the
# rescan (an unrolled chain over the row) into each of its three consumers, and the scatter
# materialises it once. Measured pinned to one core (2048 cage or 512 tank runs, one env each):
# 49 tank actions 1.0e7 against 7.3e6 env-steps/s, 11 cage actions 1.32e7 against 1.24e7,
# 6 cage actions 1.47e7 against 1.58e7-1.62e7.
READ_BACK_FROM = 8


class TrainStatic(NamedTuple):
    """Shape- and loop-setting configuration (hashable; closed over by jit)."""

    env: env.EnvConfig
    grid: Discretiser  # every run's grid, unless TrainParams.grid gives each run its own
    n_envs: int = 1  # parallel envs feeding one table
    episodes: int = 15000  # maximum training episodes per run
    chunk: int = 500  # episodes per jitted chunk
    episode_end: str = "fixed"  # "fixed" culture period or the authors' "last_bins"
    max_steps: int = 335  # steps per episode (the horizon for "fixed"; the cap for "last_bins")
    record_policy_changes: bool = True  # keep the per-episode policy change count
    stop_on: str = "table"  # what the stopping rule compares: STOP_ON
    per_env_systems: bool = False  # envs step on TrainParams.envs (training under disturbance)
    n_states: int = 0  # table rows per run; 0: grid.n_states (a padded batch: its largest run grid's)


class AgentParams(NamedTuple):
    """Numeric learning hyperparameters (pytree leaves; one value per run)."""

    alpha: Array  # learning rate
    gamma: Array  # discount factor
    eps0: Array  # initial exploration probability
    t_eps: Array  # exploration decay, episodes
    q_init: Array  # initial value of every table entry
    q_init_max_feed: Array  # added to the initial value of the largest-feeding actions
    stop_patience: Array  # unchanged-policy episodes that stop a run (whole number; 0 disables)


class TrainParams(NamedTuple):
    env: env.EnvParams  # leaves (R, ...): each run's nominal system (evaluation, stopping plan)
    agent: AgentParams
    envs: env.EnvParams | None = None  # leaves (R, E, ...): each env's own (disturbed) system, or None
    grid: discretise.GridParams | None = None  # leaves (R,): each run's own grid, or None (static.grid)


class TrainState(NamedTuple):
    """Training state of a batch of R runs, carried between chunks."""

    q: Array  # (S, R, A), the tables (aquajax.table layout)
    greedy: Array  # (S, R), int32, the greedy action of every state (one env per run), else shape (0, R)
    policy: Array  # int32, what the stopping rule remembers (see stop_memory)
    unchanged: Array  # (R,), int32, consecutive episodes without a policy change
    episode: Array  # (R,), int32, episodes trained
    stopped: Array  # (R,), bool, stopping rule met or episode budget spent
    key: Array  # (R, ...), each run's PRNG key


class EpisodeLog(NamedTuple):
    policy_changes: Array  # (R,), int32, states (or plan days) whose greedy action changed (-1 once stopped)
    final_weight: Array  # (R,), g, mean final weight of each run's envs
    env_steps: Array  # (R,), int32, env steps the run learnt from in the episode


class _StepCarry(NamedTuple):
    t: Array  # (), int32, step of the episode
    s: Array  # (E, R), int32, each env's state
    q: Array  # (S * R * A,), the flat tables
    greedy_table: Array  # (S * R,), TrainState.greedy, flat (one env per run), else shape (0,)
    w: Array  # (E, R), g
    active: Array  # (E, R), bool, env still inside its episode
    greedy: Array  # (E, R), int32, the greedy action of each env's state
    counts: Array  # (S * R * A,) all-zero scratch for duplicate writes (several envs), else shape (0,)
    memory: Array  # (S * R,), the incremental stopping rule's memory (stop_memory), else shape (0,)
    changes: Array  # (R,), int32, greedy actions changed so far this episode (incremental rule)
    steps: Array  # (R,), int32, env steps learnt from so far this episode


def table_states(static: TrainStatic) -> int:
    """Rows S of each run's table: ``static.n_states`` if set, else the grid's states."""
    return static.n_states or static.grid.n_states


def stop_memory(static: TrainStatic) -> str:
    """What :attr:`TrainState.policy` holds for the stopping rule of ``static``.

    - ``"incremental"`` (one env, ``stop_on="table"``): (S, R), for each state
      ``(e + 1) * A + g`` where e is the last episode whose updates touched it and g
      its greedy action when that episode began. Only the row updated at a step can
      change its greedy action, so the episode's count of changed states is kept
      step by step and no episode ends with a scan of the whole table.
    - ``"table"`` (several envs, whose writes to one row can coincide): (S, R), the
      greedy action of every state, compared in full after every episode (once per
      E x steps env-steps).
    - ``"plan"``: (H, R), the greedy feeding plan over the culture period.
    """
    if static.stop_on == "plan":
        return "plan"
    return "incremental" if static.n_envs == 1 else "table"


def check_static(static: TrainStatic) -> None:
    """Raise ValueError (one line) on unusable static settings, before compiling."""
    env.check_config(static.env)
    if static.stop_on not in STOP_ON:
        raise ValueError(f"unknown train.stop_on {static.stop_on!r}; allowed: {list(STOP_ON)}")
    if static.episode_end not in EPISODE_ENDS:
        raise ValueError(
            f"unknown episode_end {static.episode_end!r}; allowed: {list(EPISODE_ENDS)}"
        )
    for name in ("n_envs", "episodes", "chunk", "max_steps"):
        value = getattr(static, name)
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"train.{name}={value!r} must be an integer >= 1")
    if not (isinstance(static.n_states, int) and static.n_states >= 0):
        raise ValueError(f"n_states={static.n_states!r} must be an integer >= 0 (0: the grid's)")
    if static.episode_end == "fixed" and static.max_steps != static.env.horizon:
        raise ValueError(
            f"max_steps={static.max_steps} must equal the culture period "
            f"({static.env.horizon} steps) when episode_end='fixed'"
        )
    if static.episode_end == "last_bins" and static.max_steps < static.env.horizon:
        raise ValueError(
            f"max_steps={static.max_steps} must be >= the culture period "
            f"({static.env.horizon} steps) when episode_end='last_bins'"
        )
    if (static.episodes + 1) * static.env.n_actions >= 2**31:
        raise ValueError(f"train.episodes={static.episodes} x {static.env.n_actions} actions exceed the "
                         "stopping rule's int32 memory; train fewer episodes per run")


def check_agent(agent: AgentParams) -> None:
    """Raise ValueError (one line, naming the value) on out-of-range hyperparameters."""
    checks = {
        "alpha": lambda x: 0 < x <= 1,
        "gamma": lambda x: 0 <= x <= 1,
        "eps0": lambda x: 0 <= x <= 1,
        "t_eps": lambda x: x > 0,
        "q_init": np.isfinite,
        "q_init_max_feed": np.isfinite,
        "stop_patience": lambda x: x >= 0 and float(x).is_integer(),
    }
    allowed = {"alpha": "(0, 1]", "gamma": "[0, 1]", "eps0": "[0, 1]", "t_eps": "> 0",
               "stop_patience": "a whole number >= 0"}
    for name, ok in checks.items():
        values = np.atleast_1d(np.asarray(getattr(agent, name), float))
        for value in values:
            if not (np.isfinite(value) and ok(value)):
                raise ValueError(
                    f"agent.{name}={value} is out of range; allowed: {allowed.get(name, 'finite')}"
                )


def episode_draws(key: Array, episode: Array, n_steps: int, n_envs: int) -> Array:
    """The uniform draws of one run's episode, (n_steps, n_envs)."""
    return jax.random.uniform(jax.random.fold_in(key, episode), (n_steps, n_envs))


def tables(state: TrainState) -> Array:
    """The Q-tables of a batch as (R, S, A) (padded rows included)."""
    return table.per_run(state.q)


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


def make_train(static: TrainStatic):
    """Build the batched ``init``, ``run_chunk`` and ``train`` functions for ``static``.

    Returns:
      init(keys, params) -> TrainState
      run_chunk(state, params) -> (TrainState, EpisodeLog with leaves (chunk, R))
      train(keys, params) -> (TrainState, EpisodeLog with leaves (episodes rounded up to chunks, R))
    """
    check_static(static)
    cfg = static.env
    n_actions, n_states, n_envs = cfg.n_actions, table_states(static), static.n_envs
    memory_kind = stop_memory(static)
    max_feed_actions = (jnp.arange(n_actions) // cfg.n_temp) == cfg.n_feed - 1
    # env.step for (E, R) arrays: envs share their run's parameters (leaves (R, ...)), or each env
    # has its own (leaves (R, E, ...), training under disturbance).
    # The state's step index is one for all envs: env.WINDOW_STEP of the step's env.window.
    state_axes = env.EnvState(w=0, t=None, feed=0)
    one_run = jax.vmap(lambda s, a, p: env.step(None, s, a, p, cfg), in_axes=(state_axes, 0, 0))
    env_step = jax.vmap(one_run, in_axes=(state_axes, 0, 1 if static.per_env_systems else None))
    rollout = jax.vmap(evaluate.greedy_rollout, in_axes=(0, 0, None, 0))

    def grid_of(params: TrainParams, n_runs: int):
        return discretise.as_params(static.grid, n_runs) if params.grid is None else params.grid

    def remembered(q: Array, params: TrainParams) -> Array:
        """The stopping rule's memory at the end of an episode (stop_memory)."""
        if memory_kind == "plan":
            n_runs = q.shape[1]
            return rollout(table.per_run(q), params.env, cfg, grid_of(params, n_runs)).action.T
        return table.greedy(q)

    def init(keys: Array, params: TrainParams) -> TrainState:
        a = params.agent
        q = table.init(n_states, n_actions, max_feed_actions, a.q_init, a.q_init_max_feed)
        n_runs = q.shape[1]
        policy = (jnp.zeros((n_states, n_runs), jnp.int32) if memory_kind == "incremental"
                  else remembered(q, params))
        greedy = table.greedy(q) if n_envs == 1 else jnp.zeros((0, n_runs), jnp.int32)
        zeros = jnp.zeros((n_runs,), jnp.int32)
        return TrainState(q=q, greedy=greedy, policy=policy, unchanged=zeros, episode=zeros,
                          stopped=jnp.zeros((n_runs,), bool), key=keys)

    def done(w: Array, t: Array, grid) -> tuple[Array, Array]:
        """(terminal, episode over) flags after a step, each (E, R)."""
        if static.episode_end == "fixed":
            terminal = jnp.broadcast_to(t >= cfg.horizon, w.shape)
            return terminal, terminal
        terminal = discretise.is_last_bins(w, t, grid)
        return terminal, terminal | (t >= static.max_steps)

    def episode(state: TrainState, params: TrainParams, series: env.EnvParams) -> tuple[TrainState, EpisodeLog]:
        """One episode of every run; ``series``: the envs' systems, :func:`env.time_major`."""
        a = params.agent
        n_runs = state.episode.shape[0]
        grid = grid_of(params, n_runs)
        p_greedy = qlearning.greedy_probability(state.episode.astype(jnp.float32), a.eps0, a.t_eps)
        draws = jax.vmap(lambda k, i: episode_draws(k, i, static.max_steps, n_envs))(state.key, state.episode)
        draws = jnp.transpose(draws, (1, 2, 0))  # (steps, E, R)
        learning = ~state.stopped
        first_touch = (state.episode + 1) * n_actions  # the incremental memory's stamp of this episode
        if static.per_env_systems:
            w0 = params.envs.w0.T.astype(jnp.float32)  # (R, E) -> (E, R)
        else:
            w0 = jnp.broadcast_to(params.env.w0, (n_envs, n_runs)).astype(jnp.float32)

        def step(c: _StepCarry) -> _StepCarry:
            """One decision of every env: act, step the system, update the table."""
            t, s = c.t, c.s
            greedy_now = c.greedy
            action = _computed_once(qlearning.explore_or(greedy_now, draws[t], p_greedy, n_actions))
            env_state = env.EnvState(w=c.w, t=jnp.int32(env.WINDOW_STEP), feed=jnp.zeros_like(c.w))
            _, nxt, r, _, _ = env_step(env_state, action, env.window(series, t, time_axis=0))
            terminal, over = done(nxt.w, t + 1, grid)
            s_next = discretise.state_index(nxt.w, t + 1, grid)
            s_next, r, w_next = _computed_once(s_next), _computed_once(r), _computed_once(nxt.w)
            if n_envs == 1:  # the greedy table holds the next state's argmax: read its value only
                greedy_next = table.gather(c.greedy_table, s_next)
                best_next = c.q.at[table.entry(s_next, greedy_next, n_actions, n_runs)].get(mode="promise_in_bounds")
            else:
                greedy_next, best_next = qlearning.row_argmax_max(table.rows(c.q, s_next, n_actions))
            target = r + jnp.where(terminal, 0.0, a.gamma) * best_next
            index = table.entry(s, action, n_actions, n_runs)
            q_sa = c.q.at[index].get(mode="promise_in_bounds")
            learn = c.active & learning
            greedy_table, greedy, counts, memory, changes = c.greedy_table, c.greedy, c.counts, c.memory, c.changes
            if n_envs == 1:  # one write per run: set the entry, then rescan its row for the greedy table
                q = table.set_entries(c.q, index[0], jnp.where(learn, q_sa + a.alpha * (target - q_sa), q_sa)[0])
                rescan = qlearning.row_argmax(table.rows(q, s[0], n_actions))
                greedy_table = table.scatter(greedy_table, s[0], rescan)
                greedy_after = table.gather(greedy_table, s) if n_actions >= READ_BACK_FROM else rescan[None]
                greedy = jnp.where(s_next == s, greedy_after, greedy_next)
                if memory_kind == "incremental":
                    memory, changed = _track_greedy(c.memory, s[0], greedy_now[0], greedy_after[0],
                                                    first_touch, n_actions)
                    changes = changes + changed
            else:  # several writes per run: average them, then read the next states' rows again
                q, counts = table.scatter_mean(c.q, c.counts, index, a.alpha * (target - q_sa), learn)
                greedy = qlearning.row_argmax(table.rows(q, s_next, n_actions))
            return _StepCarry(t=t + 1, s=s_next, q=q, greedy_table=greedy_table,
                              w=jnp.where(c.active, w_next, c.w), active=c.active & ~over,
                              greedy=greedy, counts=counts, memory=memory, changes=changes,
                              steps=c.steps + jnp.sum(learn, axis=0, dtype=jnp.int32))

        def any_active(c: _StepCarry) -> Array:
            return (c.t < static.max_steps) & jnp.any(c.active)

        q_flat, greedy_table = state.q.reshape(-1), state.greedy.reshape(-1)
        zeros = jnp.zeros((n_runs,), jnp.int32)
        s0 = discretise.state_index(w0, jnp.int32(0), grid)
        start = _StepCarry(
            t=jnp.zeros((), jnp.int32), s=s0, q=q_flat, greedy_table=greedy_table, w=w0,
            active=jnp.ones((n_envs, n_runs), bool),
            greedy=(table.gather(greedy_table, s0) if n_envs == 1
                    else qlearning.row_argmax(table.rows(q_flat, s0, n_actions))),
            counts=jnp.zeros_like(q_flat) if n_envs > 1 else jnp.zeros((0,), jnp.float32),
            memory=state.policy.reshape(-1) if memory_kind == "incremental" else jnp.zeros((0,), jnp.int32),
            changes=zeros, steps=zeros,
        )
        # The episode ends once every env of every run is done (at the horizon for "fixed").
        end = jax.lax.while_loop(any_active, step, start)
        q = end.q.reshape(state.q.shape)
        if memory_kind == "incremental":
            policy, changes = end.memory.reshape(state.policy.shape), end.changes
        else:
            policy = remembered(q, params)
            changes = jnp.sum(policy != state.policy, axis=0).astype(jnp.int32)
        unchanged, episode_count, stopped = stopping_rule(state, changes, a.stop_patience, static.episodes)
        new_state = TrainState(q=q, greedy=end.greedy_table.reshape(state.greedy.shape),
                               policy=jnp.where(learning, policy, state.policy), unchanged=unchanged,
                               episode=episode_count, stopped=stopped, key=state.key)
        log = EpisodeLog(policy_changes=jnp.where(learning, changes, -1), final_weight=jnp.mean(end.w, axis=0),
                         env_steps=end.steps)
        return new_state, log

    def run_chunk(state: TrainState, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        series = env.time_major(params.envs if static.per_env_systems else params.env)

        def body(carry: TrainState, _):
            new, log = episode(carry, params, series)
            if not static.record_policy_changes:
                log = log._replace(policy_changes=jnp.zeros_like(log.policy_changes))
            return new, log

        return jax.lax.scan(body, state, None, length=static.chunk)

    def train(keys: Array, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        n_chunks = -(-static.episodes // static.chunk)
        state = init(keys, params)
        state, logs = jax.lax.scan(lambda s, _: run_chunk(s, params), state, None, length=n_chunks)
        return state, jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), logs)

    return init, run_chunk, train


def _computed_once(x: Array) -> Array:
    """``x``, computed once per step rather than inside every kernel that reads it.

    XLA:CPU fuses cheap elementwise producers (here the env step) into each consumer, and
    recomputes them per element of a consumer that reads them many times, such as a scatter
    or a gather of rows; an ``optimization_barrier`` does not stop it (the CPU compiler removes
    it first). A scatter is a kernel of its own, so its output is a buffer: copying ``x`` into
    a fresh array by one stops the recomputation. Measured pinned to one core, 32 cage runs of
    64 envs: the next weight, reward and state copied, 1.43e7-1.58e7 env-steps/s against
    1.36e7-1.38e7 (and 1.25e7-1.34e7 with the next weight copied before the state index is
    computed from it); the action copied as well, 1.81e7-1.82e7 against 1.43e7-1.45e7. One env
    per run: the same within the noise.
    """
    flat = x.reshape(-1)
    copy = jnp.zeros_like(flat).at[jnp.arange(flat.size)].set(flat, mode="promise_in_bounds", unique_indices=True)
    return copy.reshape(x.shape)


def _track_greedy(memory: Array, s: Array, before: Array, after: Array, stamp: Array, n_actions: int):
    """Update the incremental stopping rule's memory for one write per run.

    ``s`` (R,) is the state each run wrote to, ``before``/``after`` (R,) its greedy action
    before and after the write, ``stamp`` (R,) = (episode + 1) * A. A state first touched
    in this episode remembers ``before`` as the action it began the episode with.
    Returns the memory and, per run, the change (-1, 0 or +1) in the number of states
    whose greedy action differs from the one they began the episode with.
    """
    packed = table.gather(memory, s)
    fresh = packed // n_actions != stamp // n_actions
    began = jnp.where(fresh, before, packed % n_actions)
    changed = (after != began).astype(jnp.int32) - (before != began).astype(jnp.int32)
    return table.scatter(memory, s, stamp + began), changed


def split_runs(tree, devices: list) -> list:
    """``tree`` (a TrainState, or a pytree with a leading run axis) cut into one equal slice of
    runs per device, each placed on its device. R must be a multiple of the number of devices."""
    n = len(devices)

    def part(x, axis, i):
        size = x.shape[axis] // n
        return jax.device_put(jax.lax.slice_in_dim(x, i * size, (i + 1) * size, axis=axis), devices[i])

    if isinstance(tree, TrainState):
        return [TrainState(**{k: part(v, _state_axis(k), i) for k, v in tree._asdict().items()}) for i in range(n)]
    return [jax.tree_util.tree_map(lambda x, i=i: part(x, 0, i), tree) for i in range(n)]


def join_runs(states: list[TrainState]) -> TrainState:
    """The slices of :func:`split_runs` back in one TrainState (on the host's default device)."""
    return TrainState(**{k: jnp.concatenate([np.asarray(getattr(s, k)) for s in states], axis=_state_axis(k))
                         for k in TrainState._fields})


class FitResult(NamedTuple):
    state: TrainState  # the batch's final training state
    policy_changes: np.ndarray  # (R, episodes run), -1 after a run stopped
    seconds: float  # wall time of the chunks run in this call, compilation included
    compile_seconds: float  # time of the first chunk beyond the steady per-chunk time
    env_steps: np.ndarray  # (R,), int64, env steps each run learnt from (resumed runs: all of them)


class Interrupted(Exception):
    """Training stopped between two chunks on request; the checkpoint holds its state."""

    def __init__(self, episodes: int, total: int, path: Path | None):
        super().__init__(f"interrupted after {episodes}/{total} episodes")
        self.episodes, self.total, self.path = episodes, total, path


def _state_leaves(state: TrainState, changes: np.ndarray, steps: np.ndarray, chunks_done: int) -> dict:
    leaves = {f"state.{k}": np.asarray(v) for k, v in state._asdict().items()}
    leaves["policy_changes"] = changes
    leaves["env_steps"] = steps
    leaves["chunks_done"] = np.asarray(chunks_done)
    return leaves


def pad_runs(tree, n: int):
    """The first ``n`` runs of every leaf, or, for ``n`` above R, the last run repeated up to ``n``."""
    def fit_to(x, axis):
        have = x.shape[axis]
        if n <= have:
            return jax.lax.slice_in_dim(x, 0, n, axis=axis)
        extra = jnp.repeat(jax.lax.slice_in_dim(x, have - 1, have, axis=axis), n - have, axis=axis)
        return jnp.concatenate([x, extra], axis=axis)

    if isinstance(tree, TrainState):
        return TrainState(**{k: fit_to(v, _state_axis(k)) for k, v in tree._asdict().items()})
    return jax.tree_util.tree_map(lambda x: fit_to(x, 0), tree)


def _state_axis(name: str) -> int:
    """The run axis of a TrainState field."""
    return {"q": 1, "greedy": 1, "policy": 1}.get(name, 0)


def select_runs(state: TrainState, rows) -> TrainState:
    """Runs ``rows`` (a slice or an index array) of a batch's state."""
    return TrainState(**{k: v[(slice(None),) * _state_axis(k) + (rows,)] for k, v in state._asdict().items()})


class _Progress:
    """Progress between chunks: a tqdm bar on a terminal, a log line every tenth of the run otherwise.

    Its rate excludes the first chunk of the call (compilation)."""

    def __init__(self, total: int, n_chunks: int, enabled: bool, start: int):
        self.total, self.enabled, self.start = total, enabled, start
        self.every = max(1, n_chunks // 10)
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start, unit="ep", desc="[aquajax] training", file=sys.stderr)
        self.t_steady, self.steady_from, self.calls = None, start, 0

    def update(self, done: int, stopped: int, runs: int, signal: Callable[[], str]) -> None:
        """Report after a chunk; ``signal()`` (the learning signal) is computed only when shown."""
        self.calls += 1
        now = time.perf_counter()
        if self.t_steady is None:  # first chunk of this call: compilation
            self.t_steady, self.steady_from = now, done
            rate = None
        else:
            rate = (done - self.steady_from) / max(now - self.t_steady, 1e-9)
        if not self.enabled:
            return
        rate_text = "compiling" if rate is None else f"{rate:,.0f} episodes/s"
        eta = "" if not rate else f", ETA {(self.total - done) / rate:.0f} s"
        if self.bar is not None:
            self.bar.n = done
            self.bar.set_postfix_str(f"stopped {stopped}/{runs}, {rate_text}{eta}, {signal()}", refresh=True)
        elif self.calls % self.every == 0 or done >= self.total or stopped == runs:
            log.info("[aquajax] episodes %d/%d, stopped %d/%d, %s%s, %s",
                     done, self.total, stopped, runs, rate_text, eta, signal())

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def fit(
    static: TrainStatic,
    params: TrainParams,
    keys: Array,
    progress: bool = True,
    checkpoint: Path | None = None,
    fingerprint: str = "",
    should_stop: Callable[[], bool] | None = None,
    probe: Callable[[TrainState], str] | None = None,
    devices=None,
    compact_from: int = 16,
) -> FitResult:
    """Train a batch of runs in jitted chunks, reporting progress and checkpointing between chunks.

    Args:
      static: shapes and loop settings.
      params: hyperparameters with a leading run axis R on every leaf.
      keys: (R,) PRNG keys, one per run.
      progress: report episodes done, runs stopped, episodes/s (compilation excluded), ETA and
        ``probe``'s learning signal (a bar on a terminal, log lines otherwise).
      checkpoint: file to write the whole training state to after every chunk
        (:mod:`aquajax.checkpoint`); if it exists, training resumes from it (it must carry
        ``fingerprint`` and this batch's shapes).
      fingerprint: identifies the configuration a checkpoint belongs to.
      should_stop: polled after every chunk; True writes the checkpoint and raises
        :class:`Interrupted` (e.g. on SIGINT/SIGTERM).
      probe: a cheap learning signal of the state, e.g. the mean greedy MAPE.
      devices: the devices the runs are split over (default: all local devices; on a CPU the
        command lines make one per core, :mod:`aquajax.devices`). The batch is cut into equal
        parts of at most :data:`PART_RUNS` runs, each device training as many (padded by
        repeating its last run), their chunks dispatched asynchronously so that the devices
        work at once; runs are independent, so results do not depend on the number of devices.
      compact_from: once at most half the runs of a working batch of at least this many runs
        still learn, the stopped ones leave it (the next chunk compiles for the smaller batch),
        instead of stepping, masked, until the last run stops. 0: never. Results are the same.

    Stops early once every run has met its stopping rule.
    """
    n_runs = keys.shape[0]
    n_entries = n_runs * table_states(static) * static.env.n_actions
    if n_entries >= 2**31:
        raise ValueError(
            f"{n_runs} runs x {table_states(static)} states x {static.env.n_actions} actions = "
            f"{n_entries} table entries exceed the int32 index range; train fewer runs per call"
        )
    if not (isinstance(compact_from, int) and compact_from >= 0):
        raise ValueError(f"compact_from={compact_from!r} must be an integer >= 0 (0: never compact)")
    devices = list(jax.local_devices() if devices is None else devices)
    init, run_chunk, _ = make_train(static)
    state = jax.jit(init)(keys, params)
    changes, steps = np.full((n_runs, 0), -1, np.int32), np.zeros(n_runs, np.int64)
    chunks_done = 0
    expected = {f"state.{k}": list(np.shape(v)) for k, v in state._asdict().items()}
    if checkpoint is not None and Path(checkpoint).is_file():
        leaves, meta = ckpt.load(checkpoint)
        ckpt.check_compatible(meta, fingerprint, expected, Path(checkpoint))
        state = TrainState(**{k: jnp.asarray(leaves[f"state.{k}"]) for k in TrainState._fields})
        changes, chunks_done = leaves["policy_changes"], int(leaves["chunks_done"])
        steps = np.asarray(leaves["env_steps"], np.int64)
        log.info("resuming from %s after %d episodes", checkpoint, int(np.asarray(state.episode).max()))
    chunk = jax.jit(run_chunk, donate_argnums=0)
    batch = _Working(state, params, np.flatnonzero(~np.asarray(state.stopped)), devices)
    n_chunks = -(-static.episodes // static.chunk)
    bar = _Progress(static.episodes, n_chunks, progress, int(np.asarray(state.episode).max()))
    logs, t_start, first = [changes], time.perf_counter(), 0.0
    try:
        for i in range(chunks_done, n_chunks):
            if batch.size == 0:
                break
            t0 = time.perf_counter()
            log_chunk = batch.run(chunk)
            logs.append(batch.per_run(log_chunk.policy_changes.T, n_runs, -1))  # (R, chunk)
            steps = steps + batch.per_run(log_chunk.env_steps.astype(np.int64).sum(axis=0), n_runs, 0)
            if i == chunks_done:
                first = time.perf_counter() - t0
            learning = ~batch.field("stopped")
            # Compact once at most half of a working batch of >= compact_from runs still learns.
            shrink = learning.any() and 0 < compact_from <= batch.size and 2 * int(learning.sum()) <= batch.size
            if checkpoint is not None or probe is not None or shrink:
                state = batch.merged(state)
            if checkpoint is not None:
                ckpt.save(checkpoint, _state_leaves(state, np.concatenate(logs, axis=1), steps, i + 1),
                          {"fingerprint": fingerprint})
            done = max(int(np.asarray(state.episode).max()), int(batch.field("episode").max()))
            bar.update(done, n_runs - int(learning.sum()), n_runs,
                       (lambda s=state: probe(s)) if probe else (lambda: ""))
            if shrink:
                batch = _Working(state, params, batch.live[learning], devices)
            finished = i + 1 == n_chunks or not learning.any()
            if should_stop is not None and should_stop() and not finished:
                raise Interrupted(done, static.episodes, checkpoint)
            if not learning.any():
                break
    finally:
        bar.close()
    seconds = time.perf_counter() - t_start
    n_new = len(logs) - 1
    steady = (seconds - first) / max(n_new - 1, 1)
    compile_seconds = max(first - steady, 0.0) if n_new > 1 else first
    state = batch.merged(state)
    changes = np.concatenate(logs, axis=1)[:, : int(np.asarray(state.episode).max())]
    return FitResult(state=state, policy_changes=changes, seconds=seconds, compile_seconds=compile_seconds,
                     env_steps=steps)


# Most runs one jitted chunk call trains: a larger batch is cut into parts of at most this many
# runs, dispatched one after the other on each device. Measured with aquajax-bench on 2 devices
# (cage_16384x1): 2.6e7-2.9e7 env-steps/s in parts of 2048 runs against 1.5e7-2.3e7 in one part
# per device, whose tables' rows for one state no longer fit the caches together; pinned to one
# core, 4096 cage runs (one env each): 1.82e7-1.87e7 in parts of 512 or 1024 runs, 1.6e7-1.66e7
# in parts of 2048 (1024 tank runs: 9.7e6-1.0e7 in parts of 256, 512 or 1024).
PART_RUNS = 1024


def part_devices(n_runs: int, devices: list) -> list:
    """The device of each part a batch of ``n_runs`` is cut into: every device in turn, as many
    times as parts of at most :data:`PART_RUNS` runs need."""
    rounds = max(1, -(-n_runs // (PART_RUNS * len(devices))))
    return [d for _ in range(rounds) for d in devices]


class _Working:
    """The runs of a batch that :func:`fit` still trains, cut into parts over the devices
    (:func:`part_devices`).

    ``live`` are their indices in the batch; the parts hold them first, then the last
    one repeated up to a multiple of the number of parts.
    """

    def __init__(self, state: TrainState, params: TrainParams, live: np.ndarray, devices: list):
        self.live, self.size = live, len(live)
        devices = part_devices(self.size, devices)
        padded = -(-self.size // len(devices)) * len(devices)
        if self.size:
            pick = jnp.asarray(live)
            self.parts = split_runs(pad_runs(select_runs(state, pick), padded), devices)
            self.params = split_runs(pad_runs(jax.tree_util.tree_map(lambda x: x[pick], params), padded), devices)

    def run(self, chunk) -> EpisodeLog:
        """One chunk on every device at once; the log's leaves (chunk, padded runs), on the host."""
        out = [chunk(s, p) for s, p in zip(self.parts, self.params, strict=True)]
        self.parts = [s for s, _ in out]
        return jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=1), *[lg for _, lg in out])

    def field(self, name: str) -> np.ndarray:
        """One (live,) field of the working runs, on the host."""
        return np.concatenate([np.asarray(getattr(p, name)) for p in self.parts])[: self.size]

    def per_run(self, values: np.ndarray, n_runs: int, fill) -> np.ndarray:
        """``values`` of the working runs (padded runs first axis) at their places in the whole batch."""
        out = np.full((n_runs,) + values.shape[1:], fill, values.dtype)
        out[self.live] = values[: self.size]
        return out

    def merged(self, state: TrainState) -> TrainState:
        """``state`` of the whole batch with the working runs' rows replaced by theirs."""
        if not self.size:
            return state
        mine = select_runs(join_runs(self.parts), slice(0, self.size))
        pick = jnp.asarray(self.live)
        return TrainState(**{
            k: getattr(state, k).at[(slice(None),) * _state_axis(k) + (pick,)].set(getattr(mine, k))
            for k in TrainState._fields})
