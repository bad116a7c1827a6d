"""Slow checks of the main findings in docs/ (`make test-slow`, a few minutes)."""

import numpy as np
import pytest

from aquajax import config
from aquajax.experiment import pipeline


def _run(overrides):
    (result,), _ = pipeline.run(config.resolve(config.compose(overrides + ["output.progress=false"])),
                                progress=False)
    return result


@pytest.mark.slow
def test_literal_reading_underfeeds_cages_and_stops_early():
    result = _run(["mdp=literal", "train.seeds=3"])
    assert np.all(result.metrics["final_weight"] < 50.0)  # the reference ends at 433 g
    assert np.all(result.episodes < 5000) and np.all(result.converged)


@pytest.mark.slow
def test_tracking_preset_reaches_the_papers_quality_on_tanks():
    result = _run(["system=tank", "train.episodes=30000", "train.seeds=3"])
    # docs/baselines.md: the default learner's ten seeds track at 2.7-3.7 % (these three: 3.47, 3.61, 2.74 %
    # on 2026-12-22); the paper's L2 rows 4.3-7.4 %
    assert np.median(result.metrics["mape"]) < 4.0 and np.all(result.metrics["mape"] < 5.0)
    assert np.all(result.metrics["final_weight"] > 350.0)
