"""The bench scripts that turn finished runs into README figures: what they compare and what they refuse."""

import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _run(folder: Path, seed: int, returns: list[float], extra: str, wall: int = 600) -> None:
    run = folder / f"seed{seed}"
    run.mkdir(parents=True)
    (run / "done.json").write_text(json.dumps({"wall_s": wall, "extra": extra}))
    for i, value in enumerate(returns):  # a learning curve: the last step is the result
        step = 500 * (i + 1)
        (run / f"val_step{step}.json").write_text(json.dumps(
            {"global_step": step, "mean_return": value, "zero_shot_target": "data_mean", "tasks": {}}))


@pytest.fixture
def bf16_training(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "bench"))
    monkeypatch.syspath_prepend(str(REPO / "scripts"))
    import bench_bf16_training

    return bench_bf16_training


MIXED, BF16 = "--data.init_args.quality mixed", "--data.init_args.quality mixed --trainer.precision bf16-mixed"


def test_bf16_training_compares_each_precisions_last_evaluation(tmp_path, bf16_training, monkeypatch):
    fp32, bf16 = tmp_path / "fp32" / "cheetah_vel" / "full", tmp_path / "bf16" / "cheetah_vel" / "full"
    for seed, last in enumerate([-140.0, -190.0, -220.0]):
        _run(fp32, seed, [-300.0, last], MIXED, wall=660)
    for seed, last in enumerate([-150.0, -200.0, -160.0]):
        _run(bf16, seed, [-10.0, last], BF16, wall=600)  # an early high return must not count
    summary = bf16_training.compare(bf16_training.seeds(fp32, "data_mean"), bf16_training.seeds(bf16, "data_mean"))
    assert summary["fp32_mean_std"][0] == pytest.approx(-550 / 3)
    assert summary["bf16_mean_std"][0] == pytest.approx(-170.0)
    assert summary["bf16_within_fp32_spread"] is True
    assert summary["wall_ratio_fp32_over_bf16"] == pytest.approx(1.1)

    out = tmp_path / "out.json"
    monkeypatch.setattr(sys, "argv", ["bench_bf16_training.py", "--benchmark", "cheetah_vel", "--fp32", str(tmp_path / "fp32"),
                                      "--bf16", str(tmp_path / "bf16"), "--out", str(out)])
    bf16_training.main()
    written = json.loads(out.read_text())
    assert written["zero_shot_target"] == "data_mean" and len(written["bf16_runs"]) == 3

    # a bf16 mean beyond every fp32 seed is outside the spread
    worse = bf16_training.compare(bf16_training.seeds(fp32, "data_mean"),
                                  [{"seed": 0, "mean_return": -260.0, "wall_s": None}])
    assert worse["bf16_within_fp32_spread"] is False and worse["wall_ratio_fp32_over_bf16"] is None


def test_bf16_training_refuses_runs_that_differ_in_more_than_precision(tmp_path, bf16_training, monkeypatch):
    fp32, bf16 = tmp_path / "fp32" / "cheetah_vel" / "full", tmp_path / "bf16" / "cheetah_vel" / "full"
    _run(fp32, 0, [-100.0], "", wall=600)  # medium data, not mixed
    _run(bf16, 0, [-100.0], BF16)
    monkeypatch.setattr(sys, "argv", ["bench_bf16_training.py", "--benchmark", "cheetah_vel", "--fp32", str(tmp_path / "fp32"),
                                      "--bf16", str(tmp_path / "bf16"), "--out", str(tmp_path / "out.json")])
    with pytest.raises(ValueError, match="nothing else changed"):
        bf16_training.main()
    assert not (tmp_path / "out.json").exists()
    with pytest.raises(ValueError, match="need finished runs of both precisions"):
        bf16_training.compare([], bf16_training.seeds(bf16, "data_mean"))


def test_cpu_reads_the_model_and_the_flags_that_decide_bf16(tmp_path):
    from tgdt.utils.machine import bf16_in_hardware, cpu

    intel = tmp_path / "intel"
    intel.write_text("processor\t: 0\nmodel name\t: Intel(R) Xeon(R) Platinum 8481C\n"
                     "flags\t\t: fpu sse2 avx2 avx512f avx512_bf16 amx_bf16 amx_tile\n\nprocessor\t: 1\n")
    amd = tmp_path / "amd"
    amd.write_text("processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse2 avx2 fma\n")
    info = cpu(intel)
    assert info["model"] == "Intel(R) Xeon(R) Platinum 8481C"
    assert info["vector_flags"] == ["amx_bf16", "amx_tile", "avx512_bf16", "avx512f", "avx2"]
    assert bf16_in_hardware(info) is True
    assert cpu(amd)["vector_flags"] == ["avx2"] and bf16_in_hardware(cpu(amd)) is False
    unknown = cpu(tmp_path / "missing")  # not Linux
    assert unknown["vector_flags"] is None and bf16_in_hardware(unknown) is None and unknown["model"]


def test_bench_decode_refuses_bad_options_in_one_line(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "bench"))
    import bench_decode

    for bad in (["--threads", "0"], ["--repeats", "2"], ["--chunks", "64", "0"]):
        monkeypatch.setattr(sys, "argv", ["bench_decode.py", "--out", "unused.json", *bad])
        with pytest.raises(SystemExit, match=r"--threads must be >= 1, --repeats >= 3 and every --chunks >= 1, got"):
            bench_decode.main()
