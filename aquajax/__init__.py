"""aquajax: batched tabular Q-learning for fish growth trajectory tracking (JAX).

Modules, in the one direction data flows: ``growth`` (ODE), ``reference``
(desired trajectories), ``forcing`` (water conditions), ``env`` (cage and tank
systems), ``discretise`` (state grid), ``rewards``, ``qlearning``, ``train``
(batched trainer), ``evaluate`` and ``metrics``, ``config`` (Hydra settings),
``pipeline`` (train + evaluate a setup), ``io``, ``plots``, ``report``, ``cli``,
``bench``; ``loop`` is the plain-Python oracle of the trainer.
"""

from aquajax import discretise, env, evaluate, forcing, growth, metrics, qlearning, reference, rewards, train
from aquajax.env import EnvConfig, EnvParams
from aquajax.growth import GrowthParams, preset
from aquajax.train import AgentParams, TrainParams, TrainStatic, fit, make_train

__all__ = [
    "AgentParams",
    "EnvConfig",
    "EnvParams",
    "GrowthParams",
    "TrainParams",
    "TrainStatic",
    "discretise",
    "env",
    "evaluate",
    "fit",
    "forcing",
    "growth",
    "make_train",
    "metrics",
    "preset",
    "qlearning",
    "reference",
    "rewards",
    "train",
]
__version__ = "0.1.0"
