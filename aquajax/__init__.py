"""aquajax: batched tabular Q-learning for fish growth trajectory tracking (JAX).

Modules, in the one direction data flows: ``growth`` (ODE), ``reference``
(desired trajectories), ``forcing`` (water conditions), ``env`` (cage and tank
systems: one transition and the episode end), ``discretise`` (state grid),
``rewards``, ``qlearning`` (one-transition maths), ``kernels`` (XLA:CPU tuning),
``table`` (the batch's table layout), ``learners`` (plug-in tabular learners),
``train`` (the batched trainer), ``runner`` (where runs train: devices, pinned
processes; ``checkpoint`` the saved state), ``evaluate`` and
``metrics``, ``baselines`` (optimal control, MPC, dynamic programming, farm
tables), ``config`` (Hydra settings), ``pipeline`` (train + evaluate a setup),
``io``, ``provenance``, ``plots``, ``report``, ``cli``, ``bench``; ``loop`` is
the plain-Python oracle of the trainer; ``gymnax_env`` (optional extra) the
environments for gymnax agents.
"""

from aquajax import (
    baselines,
    discretise,
    env,
    evaluate,
    forcing,
    growth,
    learners,
    metrics,
    qlearning,
    reference,
    rewards,
    runner,
    train,
)
from aquajax.env import EnvConfig, EnvParams
from aquajax.growth import GrowthParams, preset
from aquajax.runner import fit
from aquajax.train import AgentParams, TrainParams, TrainStatic, make_train

__all__ = [
    "AgentParams",
    "EnvConfig",
    "EnvParams",
    "GrowthParams",
    "TrainParams",
    "TrainStatic",
    "baselines",
    "discretise",
    "env",
    "evaluate",
    "fit",
    "forcing",
    "growth",
    "learners",
    "make_train",
    "metrics",
    "preset",
    "qlearning",
    "reference",
    "rewards",
    "runner",
    "train",
]
__version__ = "0.1.0"
