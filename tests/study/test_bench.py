"""igrip bench: one small configuration per backend, in child processes."""

import importlib
import json

import pytest

from igrip_drake.cli import main
from igrip_drake.study import bench
from igrip_drake.study.bench import STAGES


def test_bench_prints_and_writes_its_figures(tmp_path, capsys):
    path = tmp_path / "bench.json"
    assert (
        main(
            [
                "bench",
                "--hands",
                "1",
                "--objects",
                "5",
                "--duration",
                "1.5",
                "--backends",
                "render,exact,none",
                "--json",
                str(path),
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "ray backends on the same cones" in out
    result = json.loads(path.read_text())
    rows = {r["backend"]: r for r in result["rows"]}
    assert set(rows) == {"render", "exact", "none"}
    for row in rows.values():
        assert row["objects"] == 5 and row["ticks"] == 40  # 45 ticks − 5 warm-up
        assert 0 < row["tick_median_ms"] <= row["tick_p95_ms"]
        assert set(row["stages_ms_per_tick"]) == set(STAGES)
        assert row["peak_rss_mb"] > 50
    backends = rows["render"]["backends"]
    assert backends["rays"] > 0 and backends["agreement"] >= 0.99
    # The ray meshes against the visual meshes they are decimated from.
    assert backends["visual_agreement"] >= 0.99
    assert backends["visual_agreement_on_hits"] >= 0.95
    assert result["ratios"]["this rays stage, render vs exact 1h×5"] > 0
    rays = {b: row["stages_ms_per_tick"]["rays"] for b, row in rows.items()}
    assert rays["none"] < 0.1 * rays["render"]  # nothing cast, nothing rendered
    assert result["ratios"]["this tick, render vs none 1h×5"] > 0


def test_bench_runs_every_backend_on_both_checkouts(tmp_path):
    params = bench.BenchParams(
        hands=(1,), objects=(4,), backends=("render", "none"), compare_root=tmp_path
    )
    plan = [(code, config["backend"]) for code, _, config in bench._Plan(params, "")]
    assert plan == [
        ("base", "render"),
        ("this", "render"),
        ("base", "none"),
        ("this", "none"),
    ]


def test_bench_skips_a_backend_the_compared_checkout_lacks(monkeypatch, tmp_path):
    def Run(config, root):
        if root == tmp_path and config["backend"] == "none":
            return {"config": config, "unsupported": "no 'none' rays"}
        stages = {name: [0.0] * 4 for name in STAGES}
        return {
            "tick_s": [0.002] * 4,
            "stages": stages,
            "compare": {},
            "peak_rss_mb": 1,
        }

    monkeypatch.setattr(bench, "RunInChild", Run)
    params = bench.BenchParams(
        hands=(1,), objects=(4,), backends=("render", "none"), compare_root=tmp_path
    )
    result = bench.RunBench(params)
    rows = [(r["code"], r["backend"]) for r in result["rows"]]
    assert rows == [("base", "render"), ("this", "render"), ("this", "none")]
    assert result["skipped"] == [f"base ({tmp_path}): no 'none' rays"]
    assert "skipped (that checkout has no such ray backend)" in bench.FormatBench(
        result
    )
    assert bench.SupportedBackends() == ("render", "exact", "none")


def test_bench_runs_the_compared_checkout_s_code_or_fails(tmp_path, capsys):
    # A checkout with a package but none of the estimator's modules: its
    # child must not fall back on this checkout's modules (an editable
    # install's import hook, or this folder first on sys.path, would serve
    # them), so the bench fails, in one line.
    (tmp_path / "igrip_drake").mkdir()
    (tmp_path / "igrip_drake" / "__init__.py").write_text("")
    args = ["bench", "--hands", "1", "--objects", "4", "--backends", "render"]
    args += ["--duration", "0.5", "--quiet", "--compare", str(tmp_path)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err.startswith("igrip: error: bench child") and str(tmp_path) in err
    assert "No module named 'igrip_drake." in err


def test_bench_finds_the_modules_it_did_not_bench(tmp_path):
    here = str(bench.Path(bench.__file__).resolve().parents[2])
    assert bench.StrayModules(here) == []
    stray = bench.StrayModules(str(tmp_path))
    assert any(s.startswith("igrip_drake.study.bench (") for s in stray)


def test_bench_imports_a_checkout_of_the_flat_layout(monkeypatch):
    # A module missing from today's layout is looked up in the old one.
    monkeypatch.setattr(bench, "OLD_LAYOUT", {"json.not_here": "json.decoder"})
    assert bench._Module("json.not_here") is importlib.import_module("json.decoder")
    with pytest.raises(ModuleNotFoundError):
        bench._Module("json.nowhere")


def test_bench_rejects_a_scene_it_cannot_build(capsys):
    assert main(["bench", "--objects", "2", "--quiet"]) == 2
    assert "--objects" in capsys.readouterr().err


def test_bench_charges_each_stage_the_method_that_does_its_work():
    # A system whose update only stores a step computed in a cache entry
    # (_CalcStep) does its work there, wherever the step is first evaluated
    # (another system's calc may pull it earlier): the stage must time it.
    for stage, methods in STAGES.items():
        for module_name, class_name, _ in methods:
            module = bench._Module(f"igrip_drake.estimator.systems.{module_name}")
            cls = getattr(module, class_name)
            if "_CalcStep" in cls.__dict__:
                assert (module_name, class_name, "_CalcStep") in methods, stage


def test_stage_timer_charges_nested_calls_to_their_own_stage():
    now = [0.0]
    timer = bench.StageTimer(clock=lambda: now[0])

    def inner():
        now[0] += 2.0

    def outer(call):
        now[0] += 1.0
        call()
        now[0] += 0.5

    timed_inner = timer.Wrap("inner", inner)
    timer.Wrap("outer", outer)(timed_inner)
    assert timer.Take() == {"inner": 2.0, "outer": 1.5}
    assert timer.Take() == {}
