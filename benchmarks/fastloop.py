"""The Q-learning algorithm of :mod:`benchmarks.loop`, one run and one env, written for speed.

:mod:`benchmarks.loop` is the readable oracle: it calls the growth function, takes
the row maxima and compares the whole greedy table after every episode. This
module computes exactly the same numbers (float64, the same operations in the
same order, so the same table bit for bit given the same draws) the way a
competent user would write a fast plain-Python loop:

- locals bound once, the table a list of floats;
- the growth step's constants per (forcing day, action) precomputed: the
  coefficient of net anabolism ``Psi * v`` and of fasting catabolism ``k``
  (for a cage the temperature is the forcing's of the day, for a tank the
  action's), so a step is two powers and a few products;
- the feed penalty of the reward per action, the time bin offset and the
  reference weight per step precomputed;
- the stopping rule's policy comparison kept incrementally: only the row
  updated at a step can change its greedy action, so the greedy action of
  every state is kept up to date (a row's argmax is recomputed only when its
  greedy entry decreased), and so is the number of states whose greedy action
  differs from the one at the end of the previous episode (a state remembers
  its episode-start action the first time its greedy action changes within an
  episode).

``aquajax-bench`` measures the batched trainer against this loop and against
the same algorithm in C (``benchmarks/loop.c``); both read the same
:func:`problem` description, and :func:`splitmix_draws` is the random stream
the C program draws, so the two can be checked against each other.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from aquajax.training.train import TrainParams, TrainStatic
from benchmarks.loop import temperature_factor, water_factors

_GOLDEN = 0x9E3779B97F4A7C15
_MASK = (1 << 64) - 1


class FastResult(NamedTuple):
    q: np.ndarray  # (S * A,) float64
    episodes: int  # episodes trained
    policy_changes: list  # per episode, states whose greedy action changed
    steps: int  # environment steps taken


def splitmix64(state: int) -> int:
    """The splitmix64 output for generator state ``state`` (a 64-bit unsigned integer)."""
    z = state & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def splitmix_uniform(seed: int, n: int) -> float:
    """Draw number ``n`` (0, 1, ...) of the stream seeded with ``seed``: a double in [0, 1).

    The generator state of draw n is ``seed + (n + 1) * 0x9E3779B97F4A7C15`` (mod 2^64) and the
    draw is the top 53 bits of its splitmix64 output times 2^-53, as in ``benchmarks/loop.c``.
    """
    return (splitmix64(seed + (n + 1) * _GOLDEN) >> 11) * 2.0**-53


def splitmix_draws(seed: int, n_steps: int) -> Callable[[int], list[float]]:
    """``episode -> n_steps`` uniforms: episode e takes draws e * n_steps ... (e + 1) * n_steps - 1
    of the splitmix64 stream seeded with ``seed`` (vectorised; equal to :func:`splitmix_uniform`)."""
    golden, seed64 = np.uint64(_GOLDEN), np.uint64(seed & _MASK)
    offsets = np.arange(1, n_steps + 1, dtype=np.uint64)

    def draws(episode: int) -> list[float]:
        with np.errstate(over="ignore"):
            z = seed64 + (np.uint64(episode * n_steps) + offsets) * golden
            z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            z = z ^ (z >> np.uint64(31))
        return ((z >> np.uint64(11)).astype(np.float64) * 2.0**-53).tolist()

    return draws


def problem(static: TrainStatic, params: TrainParams, episodes: int | None = None) -> dict:
    """Everything the algorithm reads, as plain Python numbers and lists of floats.

    The keys are those of the C program's input file (``benchmarks/loop.c``).
    """
    cfg, grid = static.env, static.grid
    if static.n_envs != 1 or cfg.integrator != "euler":
        raise ValueError("the plain loops cover n_envs=1 with the Euler integrator")
    if static.stop_on != "table":
        raise ValueError(f"the fast loops compare the greedy table only (stop_on='table'), got {static.stop_on!r}")
    if static.learner != "q_learning" or params.q0 is not None:
        raise ValueError(f"the plain loops are Q-learning from agent.q_init (learner=q_learning, no warm start), "
                         f"got learner={static.learner}{' with a warm start' if params.q0 is not None else ''}")
    fl = lambda x: float(np.asarray(x))  # noqa: E731
    lst = lambda x: [float(v) for v in np.asarray(x, np.float64).reshape(-1)]  # noqa: E731
    e, a = params.env, params.agent
    out = {f"g_{k}": fl(v) for k, v in e.growth._asdict().items()}
    out.update(
        T=lst(e.forcing.T), DO=lst(e.forcing.DO), UIA=lst(e.forcing.UIA), w_ref=lst(e.w_ref), w0=fl(e.w0),
        feeds=lst(e.feed_levels), temps=lst(e.temperatures), tank=float(cfg.system == "tank"),
        n_temp=float(cfg.n_temp), dw=float(grid.dw), dt=float(grid.dt), w_min=float(grid.w_min),
        n_wbins=float(grid.n_wbins), n_tbins=float(grid.n_tbins), c=lst(e.reward_weights), lam=fl(e.lam),
        timing=float(("current", "next", "previous").index(cfg.reward_timing)),
        last_bins=float(static.episode_end == "last_bins"), max_steps=float(static.max_steps),
        horizon=float(cfg.horizon), step_days=fl(e.step_days), substeps=float(cfg.substeps),
        alpha=fl(a.alpha), gamma=fl(a.gamma), eps0=fl(a.eps0), t_eps=fl(a.t_eps), q_init=fl(a.q_init),
        q_init_max_feed=fl(a.q_init_max_feed), stop_patience=fl(a.stop_patience),
        episodes=float(static.episodes if episodes is None else episodes),
    )
    if len(out["temps"]) < cfg.n_temp or len(out["feeds"]) != cfg.n_feed:
        raise ValueError("feed_levels/temperatures do not match the env's n_feed/n_temp")
    return out


def _growth_tables(pb: dict, n_a: int) -> tuple[list[float], list[float], int]:
    """(Psi * v, k) per (forcing day d, action a) at index d * A + a, and the number of days.

    The products are those of ``loop._growth_step`` in its order, so a step with them is exact.
    """
    g = {k[2:]: v for k, v in pb.items() if k.startswith("g_")}
    n_days = max(len(pb["T"]), len(pb["DO"]), len(pb["UIA"]))
    at = lambda xs, t: xs[min(t, len(xs) - 1)]  # noqa: E731
    n_temp, tank = int(pb["n_temp"]), pb["tank"] > 0
    pv, kk = [], []
    for d in range(n_days):
        sig, vv = water_factors(at(pb["DO"], d), at(pb["UIA"], d), g)
        for act in range(n_a):
            f = pb["feeds"][act // n_temp]
            T = pb["temps"][act % n_temp] if tank else at(pb["T"], d)
            tau = temperature_factor(T, g)
            psi = g["h"] * g["rho"] * f * g["b"] * (1 - g["a"]) * tau * sig
            pv.append(psi * vv)
            kk.append(g["kmin"] * math.exp(g["j"] * (T - g["Tmin"])))
    return pv, kk, n_days


def run(static: TrainStatic, params: TrainParams, episodes: int | None = None, draws=None,
        seed: int = 0) -> FastResult:
    """Train one table with one env, as :func:`benchmarks.loop.run` does (same result given the same draws).

    Args:
      static: as for the batched trainer (``n_envs`` 1, Euler integrator, ``stop_on="table"``).
      params: one run's parameters (scalar leaves).
      episodes: episode budget; None: ``static.episodes``. The stopping rule
        (``params.agent.stop_patience``) may end training earlier.
      draws: ``episode -> (max_steps,)`` uniforms; None: NumPy's generator seeded
        with ``seed`` (the draws of ``loop.run`` with that seed); ``"splitmix"``:
        :func:`splitmix_draws` seeded with ``seed`` (the draws of ``benchmarks/loop.c``).
    """
    pb = problem(static, params, episodes)
    n_temp, n_feed = int(pb["n_temp"]), static.env.n_feed
    n_a = n_feed * n_temp
    n_wbins, n_tbins = int(pb["n_wbins"]), int(pb["n_tbins"])
    n_s = n_wbins * n_tbins
    dt, dw, w_min = int(pb["dt"]), pb["dw"], pb["w_min"]
    H, max_steps = int(pb["horizon"]), int(pb["max_steps"])
    n_episodes, patience = int(pb["episodes"]), int(pb["stop_patience"])
    alpha, gamma, eps0, t_eps = pb["alpha"], pb["gamma"], pb["eps0"], pb["t_eps"]
    m, n, wf = pb["g_m"], pb["g_n"], pb["g_w_floor"]
    w0, substeps = pb["w0"], int(pb["substeps"])
    days = pb["step_days"] / substeps
    c0, c1, c2, c3 = pb["c"]
    lam = pb["lam"]
    timing = int(pb["timing"])

    if draws is None:
        rng = np.random.default_rng(seed)
        next_draws = lambda _: rng.random(max_steps).tolist()  # noqa: E731
    elif isinstance(draws, str):
        if draws != "splitmix":
            raise ValueError(f"draws={draws!r}: a callable, None or 'splitmix'")
        next_draws = splitmix_draws(seed, max_steps)
    else:
        next_draws = lambda ep: np.asarray(draws(ep), np.float64).tolist()  # noqa: E731

    # Precomputed per action, per forcing day and per step.
    pv, kk, n_days = _growth_tables(pb, n_a)
    feeds = [pb["feeds"][i // n_temp] for i in range(n_a)]
    fpen = [lam * (c2 * f**2 + c3 * abs(f)) for f in feeds]
    gday = [min(t, n_days - 1) * n_a for t in range(max_steps)]
    # A state is held as the index of its row, s * A: the time bin's part of it per step.
    toff = [min(t // dt, n_tbins - 1) * n_wbins * n_a for t in range(max_steps + 1)]
    w_ref = pb["w_ref"]
    at = lambda xs, t: xs[min(t, len(xs) - 1)]  # noqa: E731
    ref_day = {0: lambda t: t, 1: lambda t: t + 1, 2: lambda t: max(t - 1, 0)}[timing]
    refs = [at(w_ref, ref_day(t)) for t in range(max_steps)]
    after = timing == 1  # the error of the weight after the step
    # l2 / l1 tracking terms: 1 * e^2 + 0 * |e| is e^2 and 0 * e^2 + 1 * |e| is |e|, exactly.
    kind = 1 if (c0, c1) == (1.0, 0.0) else 2 if (c0, c1) == (0.0, 1.0) else 0
    # Episode end: a terminal transition (no bootstrap) at the horizon ("fixed"), or into the
    # last time and weight bin ("last_bins"; the max_steps cap truncates and bootstraps).
    last_bins = pb["last_bins"] > 0
    term_row = (n_s - 1) * n_a if last_bins else -1
    term_t = -1 if last_bins else H
    nw1, na1 = n_wbins - 1, n_a - 1
    # Only the stocking weight can lie below the floor (every step returns >= w_floor), so one
    # Euler step needs no clamp of its input unless w0 < w_floor.
    simple = substeps == 1 and not w0 < wf

    s0 = toff[0] + min(max(math.floor((w0 - w_min) / dw), 0), nw1) * n_a
    init = [pb["q_init"] + pb["q_init_max_feed"] * (i // n_temp == n_feed - 1) for i in range(n_a)]
    q = init * n_s
    # Per state, at its row index: the greedy action (first maximum of the row), its action at
    # the start of the episode it last changed in, and that episode.
    greedy = [init.index(max(init))] * (n_s * n_a)
    start = [0] * (n_s * n_a)
    mark = [-1] * (n_s * n_a)
    exp = math.exp

    changes, unchanged, ep, steps = [], 0, 0, 0
    while ep < n_episodes:
        p = 1.0 - eps0 * exp(-ep / t_eps)
        om = 1.0 - p
        u_all = next_draws(ep)
        diff = 0
        w, s = w0, s0
        for t in range(max_steps):
            u = u_all[t]
            if u < p:
                act = greedy[s]
            else:
                act = int((u - p) / om * n_a)
                if act > na1:
                    act = na1
            ci = gday[t] + act
            k_psi, k_cat = pv[ci], kk[ci]
            if simple:
                w2 = w + days * (k_psi * w**m - k_cat * w**n)
                if w2 < wf:
                    w2 = wf
            else:
                w2 = w
                for _ in range(substeps):
                    wc = wf if wf > w2 else w2
                    w2 = w2 + days * (k_psi * wc**m - k_cat * wc**n)
                    if w2 < wf:
                        w2 = wf
            t2 = t + 1
            x = int((w2 - w_min) / dw)
            if x < 0:
                x = 0
            elif x > nw1:
                x = nw1
            s2 = toff[t2] + x * n_a
            ref = refs[t]
            err = ((w2 if after else w) - ref) / ref
            if kind == 1:
                r = -(err**2) - fpen[act]
            elif kind == 2:
                r = -abs(err) - fpen[act]
            else:
                r = -(c0 * err**2 + c1 * abs(err)) - fpen[act]
            i = s + act
            old = q[i]
            if s2 == term_row or t2 == term_t:
                new = old + alpha * (r + 0.0 - old)
                over = True
            else:
                new = old + alpha * (r + gamma * q[s2 + greedy[s2]] - old)
                over = False
            q[i] = new
            # Keep the row's greedy action (the first maximum) up to date.
            g = greedy[s]
            if act == g:
                if new < old:
                    row = q[s:s + n_a]
                    ng = row.index(max(row))
                else:
                    ng = g
            else:
                qg = q[s + g]
                ng = act if (new > qg or (new == qg and act < g)) else g
            if ng != g:
                greedy[s] = ng
                if mark[s] != ep:  # first change of this state in the episode: g was its start action
                    mark[s], start[s] = ep, g
                    diff += 1
                else:
                    st = start[s]
                    diff += (ng != st) - (g != st)
            w, s = w2, s2
            if over:
                break
        steps += t + 1
        ep += 1
        changes.append(diff)
        unchanged = unchanged + 1 if diff == 0 else 0
        if patience > 0 and unchanged >= patience:
            break
    return FastResult(q=np.asarray(q), episodes=ep, policy_changes=changes, steps=steps)
