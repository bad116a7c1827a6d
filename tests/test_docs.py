"""The README and docs/: short, self-contained, and their Python example runs."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)]+)\)")
# 7 to 40 hex digits with at least one letter and one digit: a commit hash, not a number or a word
COMMIT = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")


def test_readme_fits_a_few_screens():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_links_stay_inside_the_repository_and_exist(page):
    text = page.read_text()
    for target in LINK.findall(text):
        if target.startswith(("http://", "https://", "#")):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT), f"{page.name}: {target} points outside the repository"
        assert path.exists(), f"{page.name}: {target} does not exist"
    assert "../shared" not in text


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_figures_name_a_date_not_a_commit(page):
    assert COMMIT.findall(page.read_text()) == []


@pytest.mark.slow  # a training and the oracle's compilation, about 26 s of CPU: make test-all
def test_the_readme_python_example_runs():
    """The README's compose / resolve / run example, on small settings."""
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert "config.compose(" in code and "config.resolve(" in code and "pipeline.run(" in code
    small = code.replace("train.episodes=3000", "train.episodes=20").replace("train.seeds=4", "train.seeds=2")
    assert small != code
    namespace: dict = {"print": lambda *args, **kwargs: None}
    exec(compile(small, "README.md", "exec"), namespace)
    point = namespace["point"]
    assert point.metrics["mape"].shape == (2,) and point.q.shape[0] == 2
    assert point.baselines["oracle"].metrics["mape"] < 5.0
