import numpy as np
import pytest

from aquajax.sim import reference


def test_thailand_daily_curve():
    ref = reference.thailand()
    assert ref.day[0] == 1 and ref.day[-1] == 336 and len(ref.day) == 336
    assert ref.w0 == pytest.approx(5.57 + (24.46 - 5.57) / 28, abs=1e-9)  # 6.24 g
    assert ref.weight[-1] == pytest.approx(433.33)
    assert ref.n_steps == 335
    # Measured points are reproduced exactly, midpoints are linear.
    assert ref.weight[ref.day == 28][0] == pytest.approx(24.46)
    assert ref.weight[ref.day == 14][0] == pytest.approx((5.57 + 24.46) / 2)
    assert np.all(np.diff(ref.weight) > 0)
    assert len(reference.thailand(0, 336).day) == 337


def _write(tmp_path, text):
    path = tmp_path / "ref.csv"
    path.write_text(text)
    return path


def test_csv_loader_interpolates(tmp_path):
    ref = reference.load_csv(_write(tmp_path, "day,weight\n0,10\n10,20\n20,40\n"))
    assert list(ref.day) == list(range(21))
    assert ref.weight[5] == pytest.approx(15.0)
    assert ref.weight[15] == pytest.approx(30.0)


@pytest.mark.parametrize(
    "text, match",
    [
        ("day,mass\n0,10\n10,20\n", "no column 'weight'"),
        ("weight\n10\n20\n", "no column 'day'"),
        ("day,weight\n0,10\n10,abc\n", "line 3: weight='abc' is not a number"),
        ("day,weight\n0,10\n10,nan\n", "weight='nan' is not finite"),
        ("day,weight\n0,10\n10,20\n10,30\n", "strictly increasing"),
        ("day,weight\n0,10\n10,0\n", "weight must be > 0 g"),
        ("day,weight\n0,10\n", "at least 2 rows"),
    ],
)
def test_csv_loader_rejects_bad_files(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        reference.load_csv(_write(tmp_path, text))


def test_csv_loader_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        reference.load_csv(tmp_path / "absent.csv")
