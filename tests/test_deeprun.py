"""aquajax-train learner=ppo: a deep run writes a tabular run's outputs and its networks (npz),
repeats itself, resumes from its checkpoint to the same policies, and aquajax-robustness and the
simulated farms read it."""

import json
import signal
import time

import commands
import jax
import numpy as np
import pytest
from omegaconf import OmegaConf

from aquajax import config
from aquajax.commands import robustness
from aquajax.commands import train as cli
from aquajax.experiment import deeprun
from aquajax.farm import seasons
from aquajax.learners.deep import deeprl
from aquajax.reporting import rundir

SHORT = ["reference.last_day=57", "discretise.w_max=80", "train.seeds=2", "baselines=[inverse]", "learner.chunks=2"]
TINY = {"ppo": ["learner=ppo", "learner.rejax.total_timesteps=2048", "learner.rejax.num_envs=8",
                "learner.rejax.num_steps=32", "learner.rejax.num_minibatches=4", "learner.rejax.num_epochs=2"]}


@pytest.mark.parametrize("overrides, message", [
    (["learner.rejax.num_envs=0"], r"learner.rejax.num_envs=0 is out of range; allowed: a whole number >= 1"),
    (["+learner.rejax.eval_freq=10"], r"learner.rejax.eval_freq is not a setting of rejax's PPO"),
    (["+learner.rejax.colour=1"], r"learner.rejax.colour is not a setting of rejax's PPO"),
    (["learner=dqn"], r"^learner=dqn was withdrawn: rejax's DQN did not learn the cage task .*; allowed: \["),
    (["learner=sac"], r"^learner=sac was withdrawn: .*\(docs/baselines.md\); allowed: \[.*'ppo'"),
    (["+grid={learner.trace_decay: [0.1, 0.2]}"], r"grid=.* needs a tabular learner"),
    (["agent.q_init_from=dp"], r"agent.q_init_from=dp: learner=ppo does not read it"),
    (["learner.observe=[water,salt]"], r"learner.observe=\['water', 'salt'\]: each entry once, from"),
    (["learner.actions=both"], r"learner.actions='both' is unknown; allowed: \['grid', 'continuous', 'continuous_b"),
    (["learner.trace_decay=0.5"], r"learner.trace_decay=0.5 is not a setting of learner=ppo"),
    (["learner.learning_rate_decay=cosine"], r"learning_rate_decay='cosine' is unknown; allowed: \['none', 'linear'\]"),
])
def test_bad_deep_settings_are_one_line_errors_before_anything_compiles(overrides, message):
    learner = [o for o in overrides if o.startswith("learner=")] or ["learner=ppo"]
    rest = [o for o in overrides if not o.startswith("learner=")]
    with pytest.raises(ValueError, match=message):
        config.resolve(config.compose(["reference.last_day=57", *learner, *rest]))


def test_ppo_s_learning_rate_falls_linearly_to_zero_over_the_run_s_gradient_steps():
    def agent(decay):
        overrides = ["reference.last_day=57", *TINY["ppo"], "learner.chunks=3", f"learner.learning_rate_decay={decay}"]
        return deeprun.agent_of(config.resolve(config.compose(overrides)))

    ppo = agent("linear")
    steps = deeprun.gradient_steps(ppo, 2048, 3)
    assert steps == 3 * 3 * 2 * 4  # chunks x rollouts of 8 x 32 steps to cover a chunk's 683 x epochs x minibatches
    for count, rate in ((0, 3e-4), (steps // 2, 1.5e-4), (steps, 0.0), (steps + 10, 0.0)):
        assert float(ppo.learning_rate(count)) == pytest.approx(rate, rel=1e-6, abs=1e-12)
    assert agent("none").learning_rate == pytest.approx(3e-4)


@pytest.mark.slow  # a tiny PPO compiled once: make test-all
def test_ppo_s_optimiser_takes_the_gradient_steps_its_schedule_spans():
    setup = config.resolve(config.compose([*SHORT, *TINY["ppo"], "learner.chunks=3"]))
    ppo = deeprun.agent_of(setup)
    states, _, _ = deeprun.fit(setup, ppo, progress=False)
    counts = [np.asarray(leaf) for leaf in jax.tree_util.tree_leaves(states.actor_ts.opt_state)
              if np.asarray(leaf).dtype == np.int32]
    assert counts and all(np.all(c == deeprun.gradient_steps(ppo, 2048, 3)) for c in counts)


def _train(name, outdir, *extra):
    """In process, what aquajax-train runs inside Hydra, Hydra's record of the configuration included."""
    cfg = config.compose([*SHORT, *TINY[name], *extra])
    (outdir / ".hydra").mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, outdir / ".hydra" / "config.yaml")
    return cli.train_from_config(cfg, outdir)


def _policies(run_dir):
    with np.load(run_dir / "policy_params.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo") / "run"
    _train("ppo", out)
    return out


@pytest.mark.slow  # a tiny agent compiled twice, 30-60 s each: make test-all
def test_a_tiny_deep_run_writes_every_output_and_repeats_itself(tmp_path, ppo_run):
    name, first = "ppo", ppo_run
    _train(name, tmp_path / "again")
    for out in (first, tmp_path / "again"):
        for file in ("metrics.json", "baselines.json", "schedule.csv", "growth.png", "policy_params.npz"):
            assert (out / file).is_file(), file
        assert not (out / "q_tables.npz").exists() and not (out / "checkpoint.npz").exists()
    a, b = _policies(first), _policies(tmp_path / "again")
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert all(v.shape[0] == 2 for v in a.values())  # a leading seed axis
    m = json.loads((first / "metrics.json").read_text())
    assert m["mape"]["per_seed"] == json.loads((tmp_path / "again" / "metrics.json").read_text())["mape"]["per_seed"]
    assert np.all(np.isfinite(m["mape"]["per_seed"])) and "converged" not in m
    assert m["settings"]["learner"] == name and m["settings"]["learner_settings"]["rejax"]["total_timesteps"] == 2048
    assert "episodes" not in m["settings"] and m["settings"]["timing"]["env_steps"] >= 2 * 2048
    assert len((first / "schedule.csv").read_text().splitlines()) == 1 + 57  # days 0..56


@pytest.mark.slow
def test_a_stopped_deep_run_resumes_to_the_uninterrupted_policies(tmp_path, ppo_run):
    class StopAfterFirstChunk(cli._StopRequest):
        def requested(self):
            return True

    out = tmp_path / "run"
    with pytest.raises(cli.runner.Interrupted, match="after 1/2 chunks"):
        cli.train_from_config(config.compose([*SHORT, *TINY["ppo"]]), out, StopAfterFirstChunk())
    assert (out / "checkpoint.npz").is_file() and not (out / "policy_params.npz").exists()
    _train("ppo", out, "resume=true")
    a, b = _policies(ppo_run), _policies(out)
    assert all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_robustness_rolls_the_deep_policies_out_beside_the_baselines(ppo_run, capsys):
    where = robustness.run(ppo_run, robustness.Settings(cages=8, mpc_cages=0))
    rows = json.loads((where / "robustness.json").read_text())["policies"]
    assert list(rows) == ["ppo_seed0", "ppo_seed1", "ppo_shield_seed0", "ppo_shield_seed1", "inverse"]
    assert all(np.isfinite(rows[k]["mape"]["p50"]) for k in rows)
    loose = robustness.run(ppo_run, robustness.Settings(cages=8, mpc_cages=0, band=0.99))
    rows = json.loads((loose / "robustness.json").read_text())["policies"]
    for i in range(2):  # a band nothing leaves: the shielded networks are the networks
        assert rows[f"ppo_shield_seed{i}"]["mape"] == rows[f"ppo_seed{i}"]["mape"]
    with pytest.raises(ValueError, match="unvisited=nearest is a table's rule"):
        robustness.run(ppo_run, robustness.Settings(cages=8, mpc_cages=0, unvisited="nearest"))


@pytest.mark.slow
def test_the_networks_farm_alone_and_shielded(ppo_run):
    """A farm of nominal fish seen exactly: the network's season is its rollout on the model; the
    shield keeps it with a band of 0.99 and falls back to the fine DP with one of 1e-7."""
    setup, learnt = rundir.load_run(ppo_run)
    with pytest.raises(ValueError, match=r"strategies=table: the run holds learner=ppo's networks; its own "
                                         r"strategies: network,network_shield"):
        seasons.check(seasons.Options(strategies=("table",)), setup)
    assert seasons.strategies_of(setup, seasons.Options())[:2] == ("network", "network_shield")

    def season(strategies, **options):
        return seasons.simulate(setup, learnt, config.scenario("none", {}),
                                seasons.Options(farms=2, mpc_farms=0, strategies=strategies, **options))[0]

    exact = season(("network",), cv=0.0, every=1000)["network"].days
    rollouts = deeprl.rollouts(learnt.algo, learnt.params, learnt.fish, setup.params.env)
    np.testing.assert_allclose(exact.w, np.asarray(rollouts.w)[:, 1:], rtol=1e-5)
    np.testing.assert_allclose(exact.ration, np.asarray(rollouts.ration), rtol=1e-5)
    assert np.all(exact.shield == -1)
    loose = season(("network", "network_shield"), band=0.99)
    assert np.all(loose["network_shield"].days.shield == 0)
    np.testing.assert_array_equal(loose["network_shield"].days.ration, loose["network"].days.ration)
    tight = season(("network_shield", "dp_fine"), band=1e-7)
    assert np.all(tight["network_shield"].days.shield == 2)
    np.testing.assert_allclose(tight["network_shield"].days.ration, tight["dp_fine"].days.ration, rtol=1e-6)


@pytest.mark.slow
def test_a_deep_learner_trains_under_disturbance(tmp_path):
    out = tmp_path / "run"
    _train("ppo", out, "disturbance=all", "train.disturbance=true", "learner.cages=16", "learner.observe=[water]",
           "learner.actions=grid")
    m = json.loads((out / "metrics.json").read_text())
    assert m["settings"]["train_disturbance"]["seed"] == 0 and np.all(np.isfinite(m["mape"]["per_seed"]))
    assert _policies(out)["policy.params.params.features.Dense_0.kernel"].shape[1] == 6  # 3 + the water's 3


@pytest.mark.e2e
def test_the_command_line_trains_stops_on_sigterm_and_resumes(tmp_path):
    out = tmp_path / "run"
    args = [*SHORT, *TINY["ppo"], "learner.chunks=100", "learner.rejax.total_timesteps=204800",
            "output.progress=false", "output.figures=false", f"hydra.run.dir={out}"]
    proc = commands.start("aquajax.commands.train", args, tmp_path)
    t0 = time.time()
    while not (out / "checkpoint.npz").is_file():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < 240
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    lines = [line for line in stderr.strip().splitlines() if line]
    assert len(lines) == 1 and "stopped by SIGTERM after" in lines[0] and "/100 chunks" in lines[0], stderr
    assert "resume=true" in lines[0] and not (out / "policy_params.npz").exists()
    resumed = commands.run("aquajax.commands.train", [*args, "resume=true"], tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming from" in (out / "cli.log").read_text() and (out / "policy_params.npz").is_file()
    assert "PPO (2 seeds)" in resumed.stdout and not (out / "checkpoint.npz").exists()


@pytest.mark.slow
def test_a_deep_runs_networks_advise_todays_ration(ppo_run):
    """Each seed's advice is its saved network's deterministic action on today's weighing."""
    import jax.numpy as jnp

    from aquajax.commands import advise as advise_command
    from aquajax.farm import advice
    from aquajax.learners.deep import deeprl
    from aquajax.sim import env

    setup, found = rundir.load_run(ppo_run)
    assert isinstance(found, deeprun.Policies)
    model = setup.params.env
    today = advice.advise(setup, found, model, day=30, weight=40.0, shield=advice.Shield(on=False))
    assert list(today["policies"])[:2] == ["ppo_seed0", "ppo_seed1"]
    state = env.EnvState(w=jnp.float32(40.0), t=jnp.int32(advice.step_of(30, setup)), feed=jnp.float32(0.0))
    for i in range(2):
        act = deeprl.deterministic_act(found.algo, jax.tree_util.tree_map(lambda x, i=i: x[i], found.params))
        f, _ = found.fish.controls(act(found.fish.observe_state(state, model)), state, model)
        assert today["policies"][f"ppo_seed{i}"]["feeding_level"] == pytest.approx(float(f))
    shielded = advice.advise(setup, found, model, day=30, weight=40.0, shield=advice.Shield(band=1e-4))
    assert all(shielded["policies"][f"ppo_seed{i}"]["shield"] == "fallback" for i in range(2))
    loose = advice.advise(setup, found, model, day=30, weight=40.0, shield=advice.Shield(band=0.99))
    for i in range(2):  # a band nothing leaves: each network's own level
        row = loose["policies"][f"ppo_seed{i}"]
        assert row["shield"] is None and row["feeding_level"] == today["policies"][f"ppo_seed{i}"]["feeding_level"]
    with pytest.raises(ValueError, match="which advise without them"):
        advise_command.run(ppo_run, advise_command.Settings(day=30, weight=40.0, records="farm.csv"))
    found_cli = advise_command.run(ppo_run, advise_command.Settings(day=30, weight=40.0))
    assert found_cli["recommended"] in found_cli["policies"]
