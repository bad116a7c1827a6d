"""Batched tabular Q-learning trainer (paper Algorithm 1).

``make_train(static)`` returns pure functions over a **batch of runs**: run r
has its own Q-table fed by ``static.n_envs`` parallel environments, and its own
numeric hyperparameters (every leaf of ``TrainParams`` has a leading run axis
R), so seeds x hyperparameter points are one compilation:

    init, run_chunk, train = make_train(static)
    state, logs = jax.jit(train)(keys, params)          # keys (R,), params leaves (R, ...)
    q = tables(state, static)                           # (R, S, A)

Training proceeds in chunks of ``static.chunk`` episodes (``lax.scan`` over
episodes, and inside a ``lax.while_loop`` over days), so that a Python loop (:func:`fit`) can report
progress between jitted chunks without host callbacks in the hot loop.

The tables of all runs live in one flat array, run index fastest:
entry (r, s, a) is at ``(s * A + a) * R + r``. All runs are on the same day at
every step and their weights are close, so the gathers and the scatter of a
step touch a small region of memory; this layout measured about twice as fast
as ``vmap`` over per-run tables (see README, "Speed").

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
  large as the Q-tables, allocated only when ``n_envs > 1``.) With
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
from aquajax import discretise, env, qlearning
from aquajax.discretise import Discretiser

Array = jax.Array
log = logging.getLogger(__name__)

EPISODE_ENDS = ("fixed", "last_bins")
# What the stopping rule compares between consecutive episodes:
#   table: the greedy action of every state (Algorithm 1 read literally)
#   plan : the greedy feeding plan, i.e. the actions of a greedy rollout over the culture period
STOP_ON = ("table", "plan")


class TrainStatic(NamedTuple):
    """Shape- and loop-setting configuration (hashable; closed over by jit)."""

    env: env.EnvConfig
    grid: Discretiser
    n_envs: int = 1  # parallel envs feeding one table
    episodes: int = 15000  # maximum training episodes per run
    chunk: int = 500  # episodes per jitted chunk
    episode_end: str = "fixed"  # "fixed" culture period or the authors' "last_bins"
    max_steps: int = 335  # steps per episode (the horizon for "fixed"; the cap for "last_bins")
    record_policy_changes: bool = True  # keep the per-episode policy change count
    stop_on: str = "table"  # what the stopping rule compares: STOP_ON
    per_env_systems: bool = False  # envs step on TrainParams.envs (training under disturbance)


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


class TrainState(NamedTuple):
    """Training state of a batch of R runs, carried between chunks."""

    q: Array  # (S * A * R,), flat Q-tables, entry (r, s, a) at (s * A + a) * R + r
    policy: Array  # int32, what the stopping rule compares: (S, R) greedy actions, or (H, R) plan
    unchanged: Array  # (R,), int32, consecutive episodes without a policy change
    episode: Array  # (R,), int32, episodes trained
    stopped: Array  # (R,), bool, stopping rule met or episode budget spent
    key: Array  # (R, ...), each run's PRNG key


class EpisodeLog(NamedTuple):
    policy_changes: Array  # (R,), int32, states (or plan days) whose greedy action changed (-1 once stopped)
    final_weight: Array  # (R,), g, mean final weight of each run's envs


class _StepCarry(NamedTuple):
    t: Array  # (), int32, step of the episode
    q: Array  # (S * A * R,)
    counts: Array  # (S * A * R,) all-zero scratch for duplicate writes (shape (0,) with one env)
    w: Array  # (E, R), g
    active: Array  # (E, R), bool, env still inside its episode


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


def tables(state: TrainState, static: TrainStatic) -> Array:
    """The Q-tables of a batch as (R, S, A)."""
    n_runs = state.episode.shape[0]
    q = state.q.reshape(static.grid.n_states, static.env.n_actions, n_runs)
    return jnp.moveaxis(q, -1, 0)


def make_train(static: TrainStatic):
    """Build the batched ``init``, ``run_chunk`` and ``train`` functions for ``static``.

    Returns:
      init(keys, params) -> TrainState
      run_chunk(state, params) -> (TrainState, EpisodeLog with leaves (chunk, R))
      train(keys, params) -> (TrainState, EpisodeLog with leaves (episodes rounded up to chunks, R))
    """
    check_static(static)
    cfg, grid = static.env, static.grid
    n_actions, n_states, n_envs = cfg.n_actions, grid.n_states, static.n_envs
    max_feed_actions = (jnp.arange(n_actions) // cfg.n_temp) == cfg.n_feed - 1
    # env.step for (E, R) arrays: envs share their run's parameters (leaves (R, ...)), or each env
    # has its own (leaves (R, E, ...), training under disturbance).
    one_run = jax.vmap(lambda s, a, p: env.step(None, s, a, p, cfg), in_axes=(0, 0, 0))
    env_step = jax.vmap(one_run, in_axes=(0, 0, None))
    per_env_step = jax.vmap(one_run, in_axes=(0, 0, 1))
    per_decision = jax.vmap(jax.vmap(qlearning.epsilon_greedy, in_axes=(0, 0, 0)), in_axes=(0, 0, None))
    per_td = jax.vmap(jax.vmap(qlearning.td_error))

    def init(keys: Array, params: TrainParams) -> TrainState:
        a = params.agent
        table = lambda q0, q_max: qlearning.initial_table(  # noqa: E731
            n_states, n_actions, max_feed_actions, q0, q_max
        )
        q = jax.vmap(table, out_axes=-1)(a.q_init, a.q_init_max_feed)  # (S, A, R)
        n_runs = q.shape[-1]
        return TrainState(
            q=q.reshape(-1),
            policy=compared_policy(q.reshape(-1), params),
            unchanged=jnp.zeros((n_runs,), jnp.int32),
            episode=jnp.zeros((n_runs,), jnp.int32),
            stopped=jnp.zeros((n_runs,), bool),
            key=keys,
        )

    def policies(q: Array) -> Array:
        """Greedy policy of every run from (S, A, R) tables -> (S, R)."""
        return qlearning.row_argmax(q, axis=1)

    def advance(w: Array, t: Array, action: Array, env_params: env.EnvParams, per_env: bool = False):
        """(weight after the step, reward) of every env (E, R) on step ``t``."""
        env_state = env.EnvState(w=w, t=jnp.full(w.shape, t, jnp.int32), feed=jnp.zeros_like(w))
        _, nxt, r, _, _ = (per_env_step if per_env else env_step)(env_state, action, env_params)
        return nxt.w, r

    def greedy_plan(q: Array, params: TrainParams) -> Array:
        """Actions (H, R) of each run's greedy rollout over the culture period."""
        runs = jnp.arange(params.env.w0.shape[0])

        def day(w: Array, t: Array):  # w: (1, R), one greedy env per run
            action = qlearning.row_argmax(rows(q, discretise.state_index(w, t, grid), runs))
            w_next, _ = advance(w, t, action, params.env)
            return w_next, action[0]

        w0 = params.env.w0.astype(jnp.float32)[None]
        _, plan = jax.lax.scan(day, w0, jnp.arange(cfg.horizon, dtype=jnp.int32))
        return plan

    def compared_policy(q: Array, params: TrainParams) -> Array:
        """What the stopping rule compares, from the flat tables."""
        if static.stop_on == "plan":
            return greedy_plan(q, params)
        return policies(q.reshape(n_states, n_actions, -1))

    def rows(q: Array, s: Array, runs: Array) -> Array:
        """Q-values of states ``s`` (E, R) -> (E, R, A)."""
        return q[(s[..., None] * n_actions + jnp.arange(n_actions)) * runs.shape[0] + runs[:, None]]

    def env_done(w: Array, t: Array) -> tuple[Array, Array]:
        """(terminal, episode over) flags after a step, each (E, R)."""
        if static.episode_end == "fixed":
            terminal = jnp.broadcast_to(t >= cfg.horizon, w.shape)
            return terminal, terminal
        terminal = discretise.is_last_bins(w, t, grid)
        return terminal, terminal | (t >= static.max_steps)

    def average_duplicates(counts: Array, index: Array, value: Array, mask: Array):
        """Divide each env's update by the number of envs of its run writing the same entry.

        ``counts`` is an all-zero scratch table shaped like the Q-tables: the
        envs' writes are counted into it, read back, and cleared again, which
        is three scatter/gathers of E * R elements instead of an E x E
        comparison per run.
        """
        if n_envs == 1:
            return counts, value
        counts = qlearning.scatter_add(counts, index, mask.astype(jnp.float32))
        seen = counts[index]
        counts = counts.at[index].set(0.0, mode="promise_in_bounds")
        return counts, value / jnp.maximum(seen, 1.0)

    def episode(state: TrainState, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        a = params.agent
        n_runs = state.episode.shape[0]
        runs = jnp.arange(n_runs)
        p_greedy = qlearning.greedy_probability(state.episode.astype(jnp.float32), a.eps0, a.t_eps)
        draws = jax.vmap(lambda k, i: episode_draws(k, i, static.max_steps, n_envs))(
            state.key, state.episode
        )  # (R, steps, E)
        learning = ~state.stopped

        draws = jnp.transpose(draws, (1, 2, 0))  # (steps, E, R)
        if static.per_env_systems:
            systems, w0 = params.envs, params.envs.w0.T.astype(jnp.float32)  # (R, E) -> (E, R)
        else:
            systems = params.env
            w0 = jnp.broadcast_to(params.env.w0, (n_envs, n_runs)).astype(jnp.float32)

        def day(carry: _StepCarry) -> _StepCarry:
            t, u = carry.t, draws[carry.t]  # (), (E, R)
            s = discretise.state_index(carry.w, t, grid)
            q_s = rows(carry.q, s, runs)
            action = per_decision(q_s, u, p_greedy)
            w_next, r = advance(carry.w, t, action, systems, static.per_env_systems)
            terminal, over = env_done(w_next, t + 1)
            q_next = rows(carry.q, discretise.state_index(w_next, t + 1, grid), runs)
            discount = jnp.where(terminal, 0.0, a.gamma)
            delta = per_td(q_s, action, r, discount, q_next)
            mask = carry.active & learning
            index = (s * n_actions + action) * n_runs + runs
            counts, delta = average_duplicates(carry.counts, index, delta, mask)
            q = qlearning.scatter_add(carry.q, index, jnp.where(mask, a.alpha * delta, 0.0))
            w = jnp.where(carry.active, w_next, carry.w)
            return _StepCarry(t=t + 1, q=q, counts=counts, w=w, active=carry.active & ~over)

        def any_active(carry: _StepCarry) -> Array:
            return (carry.t < static.max_steps) & jnp.any(carry.active)

        counts = jnp.zeros(state.q.shape if n_envs > 1 else (0,), jnp.float32)
        start = _StepCarry(t=jnp.zeros((), jnp.int32), q=state.q, counts=counts, w=w0,
                           active=jnp.ones((n_envs, n_runs), bool))
        # The episode ends once every env of every run is done (at the horizon for "fixed").
        end = jax.lax.while_loop(any_active, day, start)

        policy = compared_policy(end.q, params)
        changes = jnp.sum(policy != state.policy, axis=0).astype(jnp.int32)
        unchanged = jnp.where(changes == 0, state.unchanged + 1, 0)
        episode_count = state.episode + learning.astype(jnp.int32)
        patience_met = (a.stop_patience > 0) & (unchanged >= a.stop_patience)
        stopped = state.stopped | patience_met | (episode_count >= static.episodes)
        new_state = TrainState(
            q=end.q,
            policy=jnp.where(learning, policy, state.policy),
            unchanged=jnp.where(learning, unchanged, state.unchanged),
            episode=episode_count,
            stopped=stopped,
            key=state.key,
        )
        log = EpisodeLog(
            policy_changes=jnp.where(learning, changes, -1), final_weight=jnp.mean(end.w, axis=0)
        )
        return new_state, log

    def run_chunk(state: TrainState, params: TrainParams) -> tuple[TrainState, EpisodeLog]:
        def body(carry: TrainState, _):
            new, log = episode(carry, params)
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


class FitResult(NamedTuple):
    state: TrainState  # the batch's final training state
    policy_changes: np.ndarray  # (R, episodes run), -1 after a run stopped
    seconds: float  # wall time of the chunks run in this call, compilation included
    compile_seconds: float  # time of the first chunk beyond the steady per-chunk time


class Interrupted(Exception):
    """Training stopped between two chunks on request; the checkpoint holds its state."""

    def __init__(self, episodes: int, total: int, path: Path | None):
        super().__init__(f"interrupted after {episodes}/{total} episodes")
        self.episodes, self.total, self.path = episodes, total, path


def _state_leaves(state: TrainState, changes: np.ndarray, chunks_done: int) -> dict[str, np.ndarray]:
    leaves = {f"state.{k}": np.asarray(v) for k, v in state._asdict().items()}
    leaves["policy_changes"] = changes
    leaves["chunks_done"] = np.asarray(chunks_done)
    return leaves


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

    Stops early once every run has met its stopping rule.
    """
    n_entries = keys.shape[0] * static.grid.n_states * static.env.n_actions
    if n_entries >= 2**31:
        raise ValueError(
            f"{keys.shape[0]} runs x {static.grid.n_states} states x {static.env.n_actions} actions = "
            f"{n_entries} table entries exceed the int32 index range; train fewer runs per call"
        )
    init, run_chunk, _ = make_train(static)
    state = jax.jit(init)(keys, params)
    n_runs = keys.shape[0]
    changes = np.zeros((n_runs, 0), np.int32)
    chunks_done = 0
    expected = {f"state.{k}": list(np.shape(v)) for k, v in state._asdict().items()}
    if checkpoint is not None and Path(checkpoint).is_file():
        leaves, meta = ckpt.load(checkpoint)
        ckpt.check_compatible(meta, fingerprint, expected, Path(checkpoint))
        state = TrainState(**{k: jnp.asarray(leaves[f"state.{k}"]) for k in TrainState._fields})
        changes, chunks_done = leaves["policy_changes"], int(leaves["chunks_done"])
        log.info("resuming from %s after %d episodes", checkpoint, int(np.asarray(state.episode).max()))
    chunk = jax.jit(run_chunk, donate_argnums=0)
    n_chunks = -(-static.episodes // static.chunk)
    bar = _Progress(static.episodes, n_chunks, progress, int(np.asarray(state.episode).max()))
    logs, t_start, first = [changes], time.perf_counter(), 0.0
    try:
        for i in range(chunks_done, n_chunks):
            if bool(np.all(np.asarray(state.stopped))):
                break
            t0 = time.perf_counter()
            state, log_chunk = chunk(state, params)
            logs.append(np.asarray(log_chunk.policy_changes).T)  # (R, chunk)
            if i == chunks_done:
                first = time.perf_counter() - t0
            if checkpoint is not None:
                ckpt.save(checkpoint, _state_leaves(state, np.concatenate(logs, axis=1), i + 1),
                          {"fingerprint": fingerprint})
            done = int(np.asarray(state.episode).max())
            bar.update(done, int(np.asarray(state.stopped).sum()), n_runs,
                       (lambda s=state: probe(s)) if probe else (lambda: ""))
            finished = i + 1 == n_chunks or bool(np.all(np.asarray(state.stopped)))
            if should_stop is not None and should_stop() and not finished:
                raise Interrupted(done, static.episodes, checkpoint)
    finally:
        bar.close()
    seconds = time.perf_counter() - t_start
    n_new = len(logs) - 1
    steady = (seconds - first) / max(n_new - 1, 1)
    compile_seconds = max(first - steady, 0.0) if n_new > 1 else first
    changes = np.concatenate(logs, axis=1)[:, : int(np.asarray(state.episode).max())]
    return FitResult(state=state, policy_changes=changes, seconds=seconds, compile_seconds=compile_seconds)
