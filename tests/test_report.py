import json

import pytest

from aquajax import report


def _write(root, name, t_eps, episodes, mape):
    where = root / name
    where.mkdir(parents=True)
    metrics = {c: {"mean": 1.0, "std": 0.0, "per_seed": [1.0, 1.0]} for c in report.COLUMNS}
    for column, values in (("episodes", episodes), ("mape", mape)):
        metrics[column] = {"mean": sum(values) / len(values), "std": 0.1, "per_seed": values}
    metrics["settings"] = {"experiment": "paper_table6", "system": "tank", "dw": 10.0, "dt": 7,
                           "reward": "l2", "agent": {"alpha": 0.1, "gamma": 0.8, "t_eps": 6000.0}}
    metrics["point"] = {"agent.t_eps": t_eps}
    (where / "metrics.json").write_text(json.dumps(metrics))


def test_report_rows_and_verdicts(tmp_path):
    _write(tmp_path, "point_000", 3000.0, [100.0, 110.0, 105.0], [5.0, 5.2, 4.8])
    _write(tmp_path, "point_001", 6000.0, [80.0, 85.0, 82.0], [5.0, 5.1, 4.9])
    _write(tmp_path, "point_002", 9000.0, [50.0, 55.0, 52.0], [5.1, 4.9, 5.0])
    path = report.write_report(tmp_path)
    text = path.read_text()
    assert "| 3000 | 105 +- 0 / 26459 | 5.00 +- 0.10 / 5.56 |" in text
    assert "| 1.000 +- 0.000 / 1.045 | 5.00 |" in text  # FCR, then the median MAPE
    assert "- **holds**: longer exploration (t_eps 9000) needs fewer training episodes than 3000." in text
    assert "- **not resolved**: longer exploration tracks at least as well" in text
    rows = (tmp_path / "report.csv").read_text().splitlines()
    assert rows[0].startswith("t_eps,episodes_mean,mape_mean")
    assert len(rows) == 4 and rows[1].startswith("3000,105,5,")


def test_report_verdict_fails_when_reversed(tmp_path):
    _write(tmp_path, "a", 3000.0, [50.0, 52.0, 51.0], [5.0, 5.0, 5.0])
    _write(tmp_path, "b", 9000.0, [90.0, 95.0, 92.0], [5.0, 5.0, 5.0])
    text = report.write_report(tmp_path).read_text()
    assert "- **does not hold**: longer exploration (t_eps 9000) needs fewer" in text


def test_report_errors(tmp_path):
    with pytest.raises(ValueError, match="no metrics.json"):
        report.write_report(tmp_path)
    _write(tmp_path, "a", 3000.0, [1.0], [1.0])
    with pytest.raises(ValueError, match="unknown table 'table9'"):
        report.write_report(tmp_path, "table9")


def test_paper_comparison_line():
    summary = {c: {"mean": 1.0} for c in report.COLUMNS}
    line = report.paper_comparison({"system": "tank", "dw": 10.0, "dt": 7, "reward": "l2"}, summary)
    assert "paper Table 4 (dw 10, dt 7, l2): MAPE % 4.86" in line
    assert "no numbers for cages" in report.paper_comparison({"system": "cage"}, summary)


def test_report_puts_baselines_beside_each_row(tmp_path):
    _write(tmp_path, "point_000", 3000.0, [100.0, 110.0, 105.0], [5.0, 5.2, 4.8])
    _write(tmp_path, "point_001", 6000.0, [80.0, 85.0, 82.0], [6.0, 6.0, 6.0])
    baselines = {"oracle": {"mape": 0.75}, "dp": {"mape": 5.5}, "farm_table": {"mape": 81.4}}
    (tmp_path / "point_000" / "baselines.json").write_text(json.dumps({"baselines": baselines}))
    text = report.write_report(tmp_path).read_text()
    assert "| t_eps | Q-learning | oracle | DP | farm table | gap to oracle | gap to DP |" in text
    assert "| 3000 | 5.00 +- 0.10 | 0.75 | 5.50 | 81.40 | +4.25 | -0.50 |" in text
    assert "| 6000 | 6.00 +- 0.10 | - | - | - | - | - |" in text  # a run without baselines.json


def test_report_refuses_duplicate_configurations(tmp_path):
    _write(tmp_path / "old", "point_000", 3000.0, [100.0], [5.0])
    _write(tmp_path / "new", "point_000", 3000.0, [90.0], [4.0])
    with pytest.raises(ValueError, match="two runs of the configuration"):
        report.write_report(tmp_path)
