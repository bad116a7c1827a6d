"""The same Q-learning algorithm as :mod:`aquajax.training.train`, one run and one env, as a
plain Python loop (float64, the ``math`` module, no JAX).

It is the readable oracle the tests compare the batched trainer (and
:mod:`benchmarks.fastloop`) against, step for step with the same random draws. It
reads the same static and numeric settings. It is not a speed baseline:
``aquajax-bench`` times :mod:`benchmarks.fastloop` and ``benchmarks/loop.c``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from aquajax.training.train import TrainParams, TrainStatic


class LoopResult(NamedTuple):
    q: np.ndarray  # (S * A,) float64
    episodes: int  # episodes trained
    policy_changes: list  # per episode, states whose greedy action changed
    steps: int  # environment steps taken


def temperature_factor(T, g) -> float:
    """tau(T) of eq. 1 (plain floats; ``g`` a dict of growth coefficients)."""
    if T > g["Topt"]:
        den = (g["Topt"] - g["Tmin"]) if g["swap_tau_denominators"] else (g["Tmax"] - g["Topt"])
        x = (T - g["Topt"]) / den
    else:
        den = (g["Tmax"] - g["Topt"]) if g["swap_tau_denominators"] else (g["Topt"] - g["Tmin"])
        x = (g["Topt"] - T) / den
    return math.exp(-g["kappa"] * x**4)


def water_factors(DO, UIA, g) -> tuple[float, float]:
    """(sigma(DO), v(UIA)) of eq. 1 (plain floats); both 1 when the preset ignores DO and UIA."""
    sig, vv = 1.0, 1.0
    if g["apply_do_uia"]:
        if DO <= g["DOmin"]:
            sig = 0.0
        elif DO <= g["DOcrit"]:
            sig = (DO - g["DOmin"]) / (g["DOcrit"] - g["DOmin"])
        if UIA >= g["UIAmax"]:
            vv = 0.0
        elif UIA >= g["UIAcrit"]:
            vv = (g["UIAmax"] - UIA) / (g["UIAmax"] - g["UIAcrit"])
    return sig, vv


def _growth_step(w, f, T, DO, UIA, g, days):
    """One Euler step of eq. 1 over ``days`` (plain floats)."""
    tau = temperature_factor(T, g)
    sig, vv = water_factors(DO, UIA, g)
    k = g["kmin"] * math.exp(g["j"] * (T - g["Tmin"]))
    wc = max(w, g["w_floor"])
    psi = g["h"] * g["rho"] * f * g["b"] * (1 - g["a"]) * tau * sig
    return max(w + days * (psi * vv * wc ** g["m"] - k * wc ** g["n"]), g["w_floor"])


def run(static: TrainStatic, params: TrainParams, draws=None, seed: int = 0) -> LoopResult:
    """Train one table with one env.

    Args:
      static: as for the batched trainer (``n_envs`` must be 1; Euler integrator).
      params: one run's parameters (scalar leaves).
      draws: optional callable ``episode -> (max_steps,)`` uniforms; by default
        NumPy's generator seeded with ``seed``.
    """
    cfg, grid = static.env, static.grid
    if static.n_envs != 1 or cfg.integrator != "euler":
        raise ValueError("the plain loop covers n_envs=1 with the Euler integrator")
    g = {k: float(v) for k, v in params.env.growth._asdict().items()}
    e, a = params.env, params.agent
    w_ref = [float(x) for x in np.asarray(e.w_ref)]
    T_f, DO_f, UIA_f = (list(map(float, np.asarray(x))) for x in e.forcing)
    feeds = list(map(float, np.asarray(e.feed_levels)))
    temps = list(map(float, np.asarray(e.temperatures)))
    lam, days = float(e.lam), float(e.step_days) / cfg.substeps
    c = [float(x) for x in np.asarray(e.reward_weights)]
    alpha, gamma, eps0, t_eps = (float(x) for x in (a.alpha, a.gamma, a.eps0, a.t_eps))
    patience = int(a.stop_patience)
    n_a, n_s = cfg.n_actions, grid.n_states
    largest_feed = [i // cfg.n_temp == cfg.n_feed - 1 for i in range(n_a)]
    q = [float(a.q_init) + float(a.q_init_max_feed) * big for big in largest_feed] * n_s
    rng = np.random.default_rng(seed)
    at = lambda xs, t: xs[min(t, len(xs) - 1)]  # noqa: E731

    def state(w, t):
        wb = min(max(math.floor((w - grid.w_min) / grid.dw), 0), grid.n_wbins - 1)
        return min(t // grid.dt, grid.n_tbins - 1) * grid.n_wbins + wb

    def argmax(s):
        best, arg = q[s * n_a], 0
        for i in range(1, n_a):
            if q[s * n_a + i] > best:
                best, arg = q[s * n_a + i], i
        return arg

    def error_of(w, t):
        return (w - at(w_ref, t)) / at(w_ref, t)

    def compared_policy():
        if static.stop_on == "table":
            return [argmax(s) for s in range(n_s)]
        plan, w = [], float(e.w0)
        for t in range(cfg.horizon):
            act = argmax(state(w, t))
            f = feeds[act // cfg.n_temp]
            T = temps[act % cfg.n_temp] if cfg.system == "tank" else at(T_f, t)
            for _ in range(cfg.substeps):
                w = _growth_step(w, f, T, at(DO_f, t), at(UIA_f, t), g, days)
            plan.append(act)
        return plan

    policy = compared_policy()
    changes, unchanged, episodes, steps = [], 0, 0, 0
    while episodes < static.episodes:
        p = 1.0 - eps0 * math.exp(-episodes / t_eps)
        u_all = draws(episodes) if draws is not None else rng.random(static.max_steps)
        w, t = float(e.w0), 0
        for i in range(static.max_steps):
            u = float(u_all[i])
            s = state(w, t)
            if u < p:
                act = argmax(s)
            else:
                act = min(max(math.floor((u - p) / (1.0 - p) * n_a), 0), n_a - 1)
            f = feeds[act // cfg.n_temp]
            T = temps[act % cfg.n_temp] if cfg.system == "tank" else at(T_f, t)
            w2 = w
            for _ in range(cfg.substeps):
                w2 = _growth_step(w2, f, T, at(DO_f, t), at(UIA_f, t), g, days)
            t2 = t + 1
            if cfg.reward_timing == "current":
                err = error_of(w, t)
            elif cfg.reward_timing == "previous":
                err = error_of(w, max(t - 1, 0))
            else:
                err = error_of(w2, t2)
            r = -(c[0] * err**2 + c[1] * abs(err)) - lam * (c[2] * f**2 + c[3] * abs(f))
            if static.episode_end == "fixed":
                terminal = over = t2 >= cfg.horizon
            else:
                s2_ = state(w2, t2)
                terminal = s2_ // grid.n_wbins == grid.n_tbins - 1 and s2_ % grid.n_wbins == grid.n_wbins - 1
                over = terminal or t2 >= static.max_steps
            s2 = state(w2, t2)
            best = max(q[s2 * n_a: (s2 + 1) * n_a])
            target = r + (0.0 if terminal else gamma * best)
            q[s * n_a + act] += alpha * (target - q[s * n_a + act])
            w, t = w2, t2
            steps += 1
            if over:
                break
        episodes += 1
        new_policy = compared_policy()
        n_changed = sum(x != y for x, y in zip(new_policy, policy, strict=True))
        policy = new_policy
        changes.append(n_changed)
        unchanged = unchanged + 1 if n_changed == 0 else 0
        if patience > 0 and unchanged >= patience:
            break
    return LoopResult(q=np.asarray(q), episodes=episodes, policy_changes=changes, steps=steps)
