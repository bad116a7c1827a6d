import numpy as np
import pytest

from aquajax.evaluation import metrics


def test_metrics_by_hand():
    w = np.array([10.0, 20.0, 40.0])
    ref = np.array([10.0, 25.0, 32.0])
    rations = np.array([6.0, 12.0])
    out = {k: float(v) for k, v in metrics.summary(w, ref, rations).items()}
    assert out["mape"] == pytest.approx(100 * (0 + 5 / 20 + 8 / 40) / 3)
    assert out["mape_ref"] == pytest.approx(100 * (0 + 5 / 25 + 8 / 32) / 3)
    assert out["mae"] == pytest.approx((0 + 5 + 8) / 3)
    assert out["rmse"] == pytest.approx(np.sqrt((25 + 64) / 3))
    assert out["total_food"] == pytest.approx(18.0)
    assert out["final_weight"] == pytest.approx(40.0)
    assert out["fcr"] == pytest.approx(18.0 / 30.0)


def test_metrics_batched():
    w = np.stack([np.linspace(5, 400, 50), np.linspace(5, 300, 50)])
    ref = np.linspace(5, 400, 50)
    out = metrics.summary(w, ref, np.ones((2, 49)))
    for key in metrics.METRICS:
        assert out[key].shape == (2,), key
    assert float(out["mae"][0]) == pytest.approx(0.0, abs=1e-4)
    assert float(out["mae"][1]) > 10
