import json

import pytest

from aquajax.commands import report as report_command
from aquajax.reporting import report


def _write(root, name, t_eps, episodes, mape, experiment="paper_table6", system="tank", point=None, config=None):
    where = root / name
    where.mkdir(parents=True)
    metrics = {c: {"mean": 1.0, "std": 0.0, "per_seed": [1.0, 1.0]} for c in report.COLUMNS}
    for column, values in (("episodes", episodes), ("mape", mape)):
        metrics[column] = {"mean": sum(values) / len(values), "std": 0.1, "per_seed": values}
    metrics["settings"] = {"experiment": experiment, "system": system, "dw": 10.0, "dt": 7,
                           "reward": "l2", "agent": {"alpha": 0.1, "gamma": 0.8, "t_eps": 6000.0}}
    if config is not None:
        metrics["settings"]["config"] = config
    metrics["point"] = {"agent.t_eps": t_eps} if point is None else point
    (where / "metrics.json").write_text(json.dumps(metrics))


def test_report_rows_and_verdicts(tmp_path):
    _write(tmp_path, "point_000", 3000.0, [100.0, 110.0, 105.0, 101.0, 109.0], [5.0, 5.2, 4.8, 5.0, 5.0])
    _write(tmp_path, "point_001", 6000.0, [80.0, 85.0, 82.0, 81.0, 82.0], [5.0, 5.1, 4.9, 5.0, 5.0])
    _write(tmp_path, "point_002", 9000.0, [50.0, 55.0, 52.0, 51.0, 52.0], [5.1, 4.9, 5.0, 5.0, 5.0])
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
    _write(tmp_path, "a", 3000.0, [50.0, 52.0, 51.0, 53.0, 50.0], [5.0] * 5)
    _write(tmp_path, "b", 9000.0, [90.0, 95.0, 92.0, 91.0, 93.0], [5.0] * 5)
    text = report.write_report(tmp_path).read_text()
    assert "- **does not hold**: longer exploration (t_eps 9000) needs fewer" in text


def test_one_failed_seed_does_not_decide_a_verdict(tmp_path):
    # t_eps 9000 tracks better on 9 of 10 seeds, but one failed seed (40 %) puts its mean above 3000's
    _write(tmp_path, "a", 3000.0, [100.0] * 10, [5.0 + i / 10 for i in range(10)])
    _write(tmp_path, "b", 9000.0, [90.0] * 10, [4.0 + i / 10 for i in range(9)] + [40.0])
    text = report.write_report(tmp_path).read_text()
    assert "- **holds**: longer exploration tracks at least as well" in text
    assert "MAPE % median t_eps 9000 4.45 vs t_eps 3000 5.45 (mean 7.96" in text


def test_rank_test_against_hand_computed_values():
    # a below b in 8 of 9 pairs, one tie: P(a lower) = (8 + 0.5) / 9; exact p needs no ties, so the
    # normal approximation: U_a = 0.5, mean 4.5, sd with ties sqrt(3 * 3 / 12 * (7 - 6 / 30)) ...
    lower, p = report.rank_test([1.0, 2.0, 3.0], [3.0, 4.0, 5.0])
    assert lower == pytest.approx(8.5 / 9)
    assert 0.05 < p < 0.2  # three seeds a side cannot reach p < 0.05
    lower, p = report.rank_test([1.0, 2.0, 3.0, 4.0, 5.0], [6.0, 7.0, 8.0, 9.0, 10.0])
    assert lower == 1.0 and p == pytest.approx(2 / 252)  # exact: 2 of the C(10, 5) = 252 orderings


def test_report_errors(tmp_path):
    with pytest.raises(ValueError, match="no metrics.json"):
        report.write_report(tmp_path)
    _write(tmp_path, "a", 3000.0, [1.0], [1.0])
    with pytest.raises(ValueError, match="unknown table 'table9'"):
        report.write_report(tmp_path, "table9")


SUMMARY = {c: {"mean": 1.0} for c in report.COLUMNS}
TANK = {"system": "tank", "dw": 10.0, "dt": 7, "reward": "l2", "reference": "thailand",
        "agent": {"alpha": 0.1, "gamma": 1.0, "t_eps": 6000.0}}


def test_paper_comparison_line_for_the_matching_paper_experiment():
    line = report.paper_comparison(dict(TANK, experiment="paper_fig6_tank"), SUMMARY)
    assert "paper Table 4 (dw 10, dt 7, reward l2): MAPE % 4.86" in line
    line = report.paper_comparison(dict(TANK, experiment="paper_table5"), SUMMARY)
    assert "paper Table 5 (alpha 0.1, gamma 1): MAPE % 4.31" in line
    assert "paper Table 6 (t_eps 6000): MAPE % 5.16" in report.paper_comparison(
        dict(TANK, experiment="paper_table6"), SUMMARY)
    other = dict(TANK, experiment="paper_table6", agent={"alpha": 0.1, "gamma": 1.0, "t_eps": 5000.0})
    assert "The paper's Table 6 has no row for t_eps 5000." in report.paper_comparison(other, SUMMARY)
    cage = dict(TANK, system="cage", experiment="paper_fig5_cage")
    assert "no numbers for its cage experiment" in report.paper_comparison(cage, SUMMARY)


def test_no_paper_line_for_any_other_run():
    """An ordinary cage or tank run, or a paper experiment on the user's own curve, has no paper row."""
    assert report.paper_comparison(dict(TANK, system="cage", experiment=None), SUMMARY) is None
    assert report.paper_comparison(dict(TANK, experiment=None), SUMMARY) is None
    own_curve = dict(TANK, experiment="paper_fig6_tank", reference="my_farm.csv")
    assert report.paper_comparison(own_curve, SUMMARY) is None
    assert report.paper_comparison(dict(TANK, system="cage", experiment="paper_table4"), SUMMARY) is None


def test_report_puts_baselines_beside_each_row(tmp_path):
    _write(tmp_path, "point_000", 3000.0, [100.0, 110.0, 105.0], [5.0, 5.2, 4.8])
    _write(tmp_path, "point_001", 6000.0, [80.0, 85.0, 82.0], [6.0, 6.0, 6.0])
    baselines = {"oracle": {"mape": 0.75}, "dp": {"mape": 5.5}, "farm_table": {"mape": 81.4},
                 "table_search": {"mape": 0.94}}
    (tmp_path / "point_000" / "baselines.json").write_text(json.dumps({"baselines": baselines}))
    text = report.write_report(tmp_path).read_text()
    assert ("| t_eps | learner | oracle | best table | DP | farm table (strawman) | gap to oracle | "
            "gap to best table | gap to DP |") in text
    assert "| 3000 | 5.00 +- 0.10 | 0.75 | 0.94 | 5.50 | 81.40 | +4.25 | +4.06 | -0.50 |" in text
    assert "| 6000 | 6.00 +- 0.10 | - | - | - | - | - | - | - |" in text  # a run without baselines.json


def test_report_refuses_duplicate_configurations(tmp_path):
    _write(tmp_path / "old", "point_000", 3000.0, [100.0], [5.0])
    _write(tmp_path / "new", "point_000", 3000.0, [90.0], [4.0])
    with pytest.raises(ValueError, match="two runs of the configuration"):
        report.write_report(tmp_path)


def test_report_of_an_ordinary_grid_needs_no_table(tmp_path):
    """A grid that is no paper table: one row per point, keyed by what differs, no paper column."""
    for i, alpha in enumerate((0.1, 0.5)):
        _write(tmp_path, f"point_00{i}", None, [100.0, 100.0], [5.0 + i, 5.2 + i], experiment=None,
               system="cage", point={"agent.alpha": alpha}, config={"agent": {"alpha": 0.1}, "seed": 0})
    text = report.write_report(tmp_path).read_text()
    assert "| run | agent.alpha | episodes | MAPE % |" in text
    assert "| point_000 | 0.1 | 100 +- 0 | 5.10 +- 0.10 |" in text
    assert "| point_001 | 0.5 | 100 +- 0 | 6.10 +- 0.10 |" in text
    assert "not one of the paper's Tables 4-6" in text
    assert "nan" not in text and "conclusions" not in text
    rows = (tmp_path / "report.csv").read_text().splitlines()
    assert rows[0].startswith("run,agent.alpha,episodes_mean,mape_mean") and len(rows) == 3


def test_report_of_a_multirun_sweep_from_the_command_line(tmp_path, capsys):
    """The jobs of an ``-m`` sweep: keyed by the configuration values that differ between jobs."""
    for job, kind in (("0", "l2"), ("1", "l1")):
        _write(tmp_path, job, None, [50.0], [4.0], experiment=None, system="tank", point={},
               config={"reward": {"kind": kind, "lam": 0.1}, "train": {"seeds": 1}})
    report_command.main([str(tmp_path)])
    out = capsys.readouterr().out
    assert "| run | reward.kind |" in out and "| 0 | l2 |" in out and "| 1 | l1 |" in out
    assert "wrote" in out


def test_report_with_a_table_of_another_system_is_not_testable(tmp_path):
    """Cage runs set beside a (tank) paper table: no paper values, every conclusion "not testable"."""
    _write(tmp_path, "a", 3000.0, [50.0, 52.0], [5.0, 5.1], experiment=None, system="cage")
    _write(tmp_path, "b", 9000.0, [90.0, 95.0], [5.0, 5.2], experiment=None, system="cage")
    text = report.write_report(tmp_path, "paper_table6").read_text()
    assert "| 3000 | 51 +- 0 / - |" in text  # no paper value beside a cage run
    assert "nan" not in text
    verdicts = [line for line in text.splitlines() if line.startswith("- **")]
    assert len(verdicts) == 2 and all(v.startswith("- **not testable**") for v in verdicts)
    assert "is of tanks; runs of cages have no paper value" in text


def test_report_missing_rows_make_a_conclusion_not_testable(tmp_path):
    _write(tmp_path, "a", 3000.0, [50.0, 52.0], [5.0, 5.1])
    text = report.write_report(tmp_path).read_text()
    assert "- **not testable**: longer exploration (t_eps 9000) needs fewer training episodes than 3000. " \
           "No runs of t_eps 9000 to compare." in text
    assert "nan" not in text


def test_training_lengths_are_not_testable_when_no_run_stopped_early(tmp_path):
    """Under a preset without early stop every run trains its budget: no episode count to compare."""
    _write(tmp_path, "a", 3000.0, [300.0, 300.0], [5.0, 5.1])
    _write(tmp_path, "b", 9000.0, [300.0, 300.0], [5.0, 5.2])
    text = report.write_report(tmp_path).read_text()
    assert "- **not testable**: longer exploration (t_eps 9000) needs fewer training episodes than 3000. " \
           "Every run trained the same 300 episodes (none stopped early)." in text
