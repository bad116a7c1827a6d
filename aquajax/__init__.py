"""aquajax: learning feeding and temperature policies that make fish follow a growth curve (JAX).

The subpackages are the layers, bottom to top (``tests/test_architecture.py`` holds the order):
``sim`` (growth model, water, reference, rewards, the cage/tank env, disturbed systems),
``tabular`` (state grid, TD maths, table layout, what a table deploys), ``evaluation``
(rollouts, metrics), ``learners`` (plug-in tabular learners; ``deep``: gymnax and rejax),
``baselines`` (the yardsticks), ``training`` (the batched trainer and the runner's loop),
``config`` (schema and Hydra composition), ``experiment`` (a setup trained and judged),
``farm`` (records, calibration, advice, online learning, simulated farms), ``outputs`` (run
directories, figures, reports) and ``commands`` (the console scripts). The names below are
re-exported for convenience.
"""

import importlib.metadata

from aquajax import baselines, learners
from aquajax.evaluation import evaluate, metrics
from aquajax.sim import env, forcing, growth, reference, rewards
from aquajax.sim.env import EnvConfig, EnvParams
from aquajax.sim.growth import GrowthParams, preset
from aquajax.tabular import discretise, qlearning
from aquajax.training import runner, train
from aquajax.training.runner import fit
from aquajax.training.train import AgentParams, TrainParams, TrainStatic, make_train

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
__version__ = importlib.metadata.version("aquajax")  # pyproject.toml's
