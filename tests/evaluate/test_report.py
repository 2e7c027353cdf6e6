"""The evaluation report on tiny data: documented files and keys, and numbers that add up."""

import json

import numpy as np
import pytest

from weldgroove.evaluate.report import SECTION_NAMES, run_methods, write_report
from weldgroove.evaluate.sections import error_by_level, noise_level, section_table


def test_section_table_numbers():
    err = np.array([[9, 0.1, 9, 0.3, 9], [9, 0.5, 9, 0.7, 9], [9, 1.0, 9, np.nan, 9]], float)
    rows = section_table(err, np.array([0, 0, 3]), inner=(1, 3), names=SECTION_NAMES)
    assert [r["section"] for r in rows] == [0, 3]
    assert rows[0]["name"] == SECTION_NAMES[0] and rows[0]["n_profiles"] == 2
    assert rows[0]["inner"]["mean_mm"] == pytest.approx(0.4)
    assert rows[0]["inner"]["std_mm"] == pytest.approx(np.std([0.1, 0.3, 0.5, 0.7]))
    assert rows[0]["all"]["max_mm"] == pytest.approx(9.0)
    assert rows[1]["missing"] == pytest.approx(0.5)
    assert rows[1]["inner"]["mean_mm"] == pytest.approx(1.0)


def test_noise_level_counts_displaced_lost_and_added_points():
    ideal = np.zeros((1, 100, 2))
    ideal[0, :, 0] = np.arange(100)
    ideal[0, 90:] = np.nan  # no surface there
    raw = ideal.copy()
    raw[0, :5, 1] += 1.0  # displaced
    raw[0, 5:8] = np.nan  # lost
    raw[0, 95] = [95.0, 3.0]  # a point where the ideal profile has none
    lvl = noise_level(raw, ideal)
    assert lvl[0] == pytest.approx(9 / 91)
    rows = error_by_level(np.full((1, 5), 0.2), lvl)
    assert len(rows) == 1 and rows[0]["lo"] <= lvl[0] <= rows[0]["hi"]


@pytest.fixture(scope="module")
def tiny_scan(tmp_path_factory):
    from weldgroove.io.dataset import load_dataset
    from weldgroove.simulate.config import load_config
    from weldgroove.simulate.generate import generate_dataset

    path = tmp_path_factory.mktemp("scan") / "scan.h5"
    generate_dataset(load_config("test"), path, 24, seed=5, scan="full")
    return load_dataset(path)


def test_report_files_and_keys(tiny_scan, tmp_path):
    res = run_methods(tiny_scan.profiles, ["derivative", "ransac"], groove_type="tjoint")
    assert all(len(v) == 24 for v in res.values())
    metrics = write_report(tmp_path, tiny_scan, res, source="tiny")
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["n_profiles"] == 24 and set(on_disk["methods"]) == {"derivative", "ransac"}
    for m in on_disk["methods"].values():
        for block in ("inner", "all"):
            assert {"mean_mm", "p50_mm", "p95_mm", "max_mm"} <= set(m[block])
        assert set(m["points"]) == {"P1", "P2", "P3", "P4", "P5"}
        assert sum(m["status_counts"].values()) == 24
        assert m["wrong_ok_rate"] == 0.0  # measured: neither baseline says ok on a wrong answer
    # median_ms is the median whole time per profile ("total" already holds the parts).
    for name, v in res.items():
        total = np.median([r.timings_ms["total"] for r in v])
        assert on_disk["methods"][name]["median_ms"] == pytest.approx(total)
        assert len(m["sections"]) == 6  # a full scan covers every section
        assert sum(s["n_profiles"] for s in m["sections"]) == 24
        assert all({"mean_mm", "std_mm"} <= set(s["inner"]) for s in m["sections"])
    for f in (
        "fig4_noisy_profile.png",
        "fig5_flat_leg.png",
        "fig5_curved_leg.png",
        "fig6_sections.png",
        "error_vs_noise.png",
        "report.md",
    ):
        assert (tmp_path / f).stat().st_size > 1000, f
    md = (tmp_path / "report.md").read_text()
    assert "| derivative |" in md and "fig6_sections.png" in md
    # The report's tables carry metrics.json's numbers: the accuracy row and the section row.
    assert metrics == on_disk
    r = on_disk["methods"]["ransac"]
    rows = [line.split("|")[1:-1] for line in md.splitlines() if line.startswith("| ransac |")]
    acc, _per_point, per_section = rows
    assert float(acc[1]) == pytest.approx(r["inner"]["mean_mm"], abs=5e-4)
    assert float(acc[3]) == pytest.approx(r["all"]["mean_mm"], abs=5e-4)
    assert float(acc[7]) == pytest.approx(r["wrong_ok_rate"], abs=5e-4)
    means = [float(c.split("±")[0]) for c in per_section[1:]]
    np.testing.assert_allclose(means, [s["inner"]["mean_mm"] for s in r["sections"]], atol=5e-4)
    # Measured on this scan (seed 5, calibrated noise): RANSAC inner mean 1.17 mm, the
    # second-derivative detector 3.07 mm.
    assert r["inner"]["mean_mm"] < 1.5
    assert on_disk["methods"]["derivative"]["inner"]["mean_mm"] > r["inner"]["mean_mm"]
