"""The benchmark protocol (reference §5): groove-type check, CPU model, p95, data-fit figures."""

from __future__ import annotations

import platform

import numpy as np
import pytest

from weldgroove.baselines import DerivativeExtractor, RansacExtractor
from weldgroove.baselines.bench import compare_methods, data_fit, format_table, synthetic_set
from weldgroove.evaluate.bench import _summary, cpu_model, format_bench, machine_info, run_bench


def test_bench_refuses_profiles_of_another_groove_type():
    from weldgroove.model.runtime import ModelError

    profiles, _ = synthetic_set("vgroove", 2, seed=0, noise="clean")
    with pytest.raises(ModelError) as exc:
        run_bench(profiles, model_name="tjoint-v1", n_cnn=1, groove_type="vgroove")
    msg = str(exc.value)
    assert msg == "a vgroove dataset, the model 'tjoint-v1' is for tjoint"
    assert "\n" not in msg


def _write_vgroove(path, write_dataset, n=4):
    profiles, truth = synthetic_set("vgroove", n, seed=3, noise="rough")
    return write_dataset(path, profiles, truth, "vgroove", ideal=None, derivative=None)


def test_bench_cli_refuses_a_vgroove_dataset_with_the_tjoint_model(tmp_path, write_dataset):
    from typer.testing import CliRunner

    from weldgroove.cli import app

    data = _write_vgroove(tmp_path / "v.h5", write_dataset)
    r = CliRunner().invoke(app, ["bench", "--data", str(data), "--n", "2"])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines == ["error: a vgroove dataset, the model 'tjoint-v1' is for tjoint"]


def test_machine_record_names_the_cpu_model():
    name = cpu_model()
    try:
        with open("/proc/cpuinfo") as f:
            models = [ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")]
    except OSError:
        models = []
    if models:
        assert name == " ".join(models[0].split())
    else:
        assert name == (platform.processor() or platform.machine() or "unknown")
    m = machine_info(threads=1)
    assert m["processor"] == name and m["machine"] == platform.machine() and m["threads"] == 1


def test_summaries_report_p95():
    ms = np.arange(1.0, 101.0)  # 1 … 100 ms
    s = _summary(ms)
    assert s["median_ms"] == 50.5 and s["p95_ms"] == pytest.approx(95.05)
    assert s["p99_ms"] == pytest.approx(99.01)
    table = format_bench({"stages": {"extract": s}})
    assert "p95 ms" in table.splitlines()[0] and "95.0500" in table


def test_compare_methods_reports_the_data_fit():
    profiles, truth = synthetic_set("tjoint", 4, seed=1, noise="clean")
    rows = compare_methods(
        {"ransac": RansacExtractor("tjoint"), "derivative": DerivativeExtractor("tjoint")},
        profiles,
        truth,
        warmup=1,
    )
    rx, dx = rows
    assert rx["p95_ms"] >= rx["median_ms"] and "p95_ms" in dx
    # exact piecewise-linear profiles: the template fits every point, none is removed
    assert rx["fitted"] == 4 and rx["removed_frac"] == 0.0
    assert rx["fit_rms_mm"] < 0.005 and rx["fit_max_mm"] < 0.05  # measured 0.000 / 0.000 mm
    assert "fit_rms_mm" not in dx
    text = format_table(rows)
    assert "fit rms" in text and "removed" in text and "—" in text.splitlines()[2]


def test_data_fit_with_ghosts_and_spikes():
    # One ghost run and six spikes per profile (σ = 0.02 mm roughness), 5 T-joints: measured
    # removed fraction 0.07–0.17 per profile (mean 0.126), data-fit rms 0.014–0.039 mm (median
    # 0.015), maximum 0.04–0.24 mm (median 0.058).
    profiles, _ = synthetic_set("tjoint", 5, seed=0, noise="ghosts")
    rx = RansacExtractor("tjoint")
    fits = [rx.fit(p) for p in profiles]
    f = data_fit(fits)
    assert f["fitted"] == 5
    assert 0.05 < f["removed_frac"] < 0.2
    assert 0.01 < f["fit_rms_mm"] < 0.03
    assert f["fit_max_mm"] > f["fit_rms_mm"]
    for r in fits:  # the maximum is over the points kept, so it stays below the outlier cut
        assert r.fit_max_mm <= max(0.3, 3 * r.features.rms_mm) + 1e-9


def test_bench_script_refuses_a_model_of_another_groove_type():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_baselines.py"
    spec = importlib.util.spec_from_file_location("bench_baselines_groove", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with pytest.raises(SystemExit) as exc:
        mod.main(["--groove", "vgroove", "--n", "1", "--model", "tjoint-v1"])
    assert str(exc.value) == "error: a vgroove dataset, the model 'tjoint-v1' is for tjoint"


@pytest.mark.parametrize("groove_type", ["tjoint", "vgroove"])
def test_baselines_do_not_depend_on_the_column_order(groove_type):
    """A profile whose columns run from +x to -x is read in rising x, as the CNN extractor reads
    it: the same points, status and (reversed) noise mask as in rising order. (RANSAC's draws
    follow the point order: descending columns used to give another result, 0.05 mm apart and
    once another status.)"""
    profiles, _ = synthetic_set(groove_type, 6, seed=5, noise="rough")
    for ext in (RansacExtractor(groove_type), DerivativeExtractor(groove_type)):
        for p in profiles:
            a, b = ext(p), ext(p[::-1])
            assert a.status is b.status and a.message == b.message
            np.testing.assert_array_equal(a.points, b.points)
            np.testing.assert_array_equal(a.noise_mask, b.noise_mask[::-1])
