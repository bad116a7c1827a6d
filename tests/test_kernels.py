"""The trainer's step is a fixed number of XLA:CPU kernels, counted in the compiled program.

A step of a small batch costs about its kernel count times a few hundred nanoseconds of dispatch
(docs/performance.md), so a change that adds kernels to the step fails here rather than in a
timing. ``aquajax.training.profile.step_kernels`` counts the instructions of the compiled step loop
(its body and condition) that launch work: fusions, copies, scatters. The figures are the counts measured
with jax/jaxlib 0.10.2 on x86-64 (2026-12-24) for 64 runs (8 runs give one fewer for cages); a change
that lowers one should lower its figure.
"""

import jax
import pytest

from aquajax import config
from aquajax.training import profile, train

# name: (overrides, most kernels per step). mdp=literal with learner=q_learning is aquajax-bench's
# setting; the default learner (q_lambda, mdp=tracking) is what `make run` trains.
STEPS = {
    "cage": (["mdp=literal", "learner=q_learning"], 33),
    "cage_envs": (["mdp=literal", "learner=q_learning", "train.envs_per_run=4"], 29),
    "tank": (["system=tank", "mdp=literal", "learner=q_learning"], 35),
    "tank_envs": (["system=tank", "mdp=literal", "learner=q_learning", "train.envs_per_run=4"], 30),
    "default_cage": ([], 40),
    "default_tank": (["system=tank"], 43),
}


def _kernels(overrides: list[str], runs: int = 64) -> dict[str, int]:
    setup = config.resolve(config.compose([*overrides, "train.chunk=1", "baselines=[]", f"train.seeds={runs}"]))
    params, keys, _ = config.batch(setup)
    init, run_chunk, _ = train.make_train(setup.static)
    state = jax.eval_shape(init, keys, params)
    return profile.step_kernels(jax.jit(run_chunk).lower(state, params).compile().as_text())


@pytest.mark.parametrize("name", list(STEPS))
def test_the_step_has_at_most_its_documented_kernels(name):
    overrides, most = STEPS[name]
    counts = _kernels(overrides)
    assert counts["total"] <= most, f"{name}: {counts} (documented: at most {most} kernels a step)"
    assert counts["total"] >= 5  # the step loop was found (not the draws' small loops)
