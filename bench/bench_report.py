"""README's performance section, from the bench JSONs (no hand-copied figures).

    python bench/bench_report.py            # prints the section
    python bench/bench_report.py --readme   # writes it into README.md between its markers
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def section(speed: dict, bf16: dict[str, dict], memory: dict[str, dict], bf16_training: dict[str, dict] | None = None,
            other_machines: dict[str, dict] | None = None, decode: dict[str, dict] | None = None) -> str:
    t, e, x = speed["training_steps_per_s"], speed["zero_shot_evaluation"], speed.get("speedup", {})
    machine = speed["machine"]
    lines = [
        f"`bench/results/cheetah_vel_cpu.json` (revision {speed['revision']}; {machine['processor']}, "
        f"{machine['cpu_count']} cores, torch {machine['torch']}, load average {machine.get('load_average_1min_at_start', float('nan')):.2f} "
        f"at the start; every figure from one run, each in a fresh process). Training at {speed['train_threads']} thread, Cheetah-vel medium, "
        f"conf/cheetah_vel.yaml's model and batch of {speed['data']['batch_size']} segments:",
        "",
        "| training steps/s | fp32 | bf16 autocast |",
        "|---|---|---|",
        f"| TG-DT (TBC + TBM + DT), this revision | {t['tgdt_full_fp32']:.2f} | {t['tgdt_full_bf16']:.2f} |",
    ]
    for rev, ref in speed.get("reference", {}).items():
        lines.append(f"| TG-DT at {rev} | {ref['training_steps_per_s']['tgdt_full_fp32']:.2f} | |")
    lines += [
        f"| text-off control | {t['tgdt_text_off_fp32']:.2f} | |",
        f"| Hugging Face `DecisionTransformerModel`, same size | {t['hf_decision_transformer_fp32']:.2f} | |",
        "",
        f"Zero-shot evaluation of {e['tasks']} test tasks x {e['episodes_per_task']} episodes at "
        f"{speed['eval_threads']} threads:",
        "",
        "| evaluation | seconds | peak memory |",
        "|---|---|---|",
        f"| batched, this revision, fp32 | {e['batched_s_fp32']:.1f} | {e['peak_rss_mb_fp32']:.0f} MB |",
        f"| batched, this revision, bf16 autocast | {e['batched_s_bf16']:.1f} | {e['peak_rss_mb_bf16']:.0f} MB |",
    ]
    for rev, ref in speed.get("reference", {}).items():
        lines.append(f"| batched, {rev}, fp32 | {ref['zero_shot_batched_s_fp32']:.1f} | |")
    if "unbatched_full_recompute" in e:
        u = e["unbatched_full_recompute"]
        lines.append(f"| one episode at a time, window recomputed each step ({u['revision']}; {u['note']}) | "
                     f"{u['estimate_s']:.0f} | |")
    if x:
        lines += ["", "Speed-ups: " + ", ".join(f"{k.replace('_', ' ')} {v:.2f}x" for k, v in x.items()) + "."]
    for benchmark, b in bf16.items():
        lines += [
            "",
            f"bf16 inference on {len(b['checkpoints'])} trained {benchmark} checkpoints "
            f"(`bench/results/bf16_inference_{benchmark}.json`, {b['machine']['threads']} threads): zero-shot return "
            f"{b['fp32_mean_std'][0]:.1f} +- {b['fp32_mean_std'][1]:.1f} in fp32 against "
            f"{b['bf16_mean_std'][0]:.1f} +- {b['bf16_mean_std'][1]:.1f} in bf16 (mean absolute difference per "
            f"checkpoint {b['mean_abs_difference']:.1f}), {b['speedup']:.2f}x faster.",
        ]
    for benchmark, b in (bf16_training or {}).items():
        lines += ["", training_precision(benchmark, b)]
    for name, other in (other_machines or {}).items():
        lines += ["", other_machine(name, other)]
    for name, d in (decode or {}).items():
        lines += ["", decode_floor(name, d)]
    if memory:
        lines += ["", memory_table(memory)]
    return "\n".join(lines)


def _relative(bf16_over_fp32_time: float) -> str:
    """bf16 against fp32, from the ratio of their times: "10.7x slower" or "1.7x faster"."""
    r = bf16_over_fp32_time
    return f"{r:.1f}x slower" if r >= 1 else f"{1 / r:.1f}x faster"


def other_machine(name: str, b: dict) -> str:
    """The same bench on another CPU (bench/results/cheetah_vel_cpu_<machine>.json), in one paragraph."""
    t, e, cpu = b["training_steps_per_s"], b["zero_shot_evaluation"], b["machine"].get("cpu", {})
    flags = ", ".join(cpu.get("vector_flags") or []) or "unknown"
    return (
        f"On another CPU (`bench/results/{name}`, revision {b['revision']}; {cpu.get('model', b['machine']['processor'])}, "
        f"vector instructions {flags}; {b['train_threads']} training thread, {e['tasks']} tasks x {e['episodes_per_task']} "
        f"evaluation episodes at {b['eval_threads']} threads): TG-DT trains at {t['tgdt_full_fp32']:.2f} steps/s in fp32 and "
        f"{t['tgdt_full_bf16']:.2f} under bf16 autocast ({_relative(t['tgdt_full_fp32'] / t['tgdt_full_bf16'])}), the text-off "
        f"control at {t['tgdt_text_off_fp32']:.2f} and Hugging Face's DT at {t['hf_decision_transformer_fp32']:.2f}; the "
        f"evaluation takes {e['batched_s_fp32']:.1f} s in fp32 and {e['batched_s_bf16']:.1f} s in bf16 "
        f"({_relative(e['batched_s_bf16'] / e['batched_s_fp32'])})"
        + (f", decoding {e['chunk_size']} environments per call" if e.get("chunk_size") else "")
        + "." + _against_references(b)
    )


def _against_references(b: dict) -> str:
    """The run's reference revisions and the one-at-a-time loop, in a sentence (empty when it measured none)."""
    t, e = b["training_steps_per_s"], b["zero_shot_evaluation"]
    parts = [f"{rev} trains at {ref['training_steps_per_s']['tgdt_full_fp32']:.2f} steps/s "
             f"({t['tgdt_full_fp32'] / ref['training_steps_per_s']['tgdt_full_fp32']:.2f}x in fp32 now) and evaluates in "
             f"{ref['zero_shot_batched_s_fp32']:.1f} s ({ref['zero_shot_batched_s_fp32'] / e['batched_s_fp32']:.2f}x)"
             for rev, ref in (b.get("reference") or {}).items()]
    if "unbatched_full_recompute" in e:
        u = e["unbatched_full_recompute"]
        parts.append(f"one episode at a time with the window recomputed each step ({u['revision']}) would take "
                     f"{u['estimate_s']:.0f} s ({u['note']})")
    return (" In the same run, " + "; ".join(parts) + ".") if parts else ""


def decode_floor(name: str, d: dict) -> str:
    """bench/bench_decode.py's JSON in one paragraph: the chunked decode call and the evaluation's FLOP floor."""
    cpu = d["machine"].get("cpu", {})
    ms, speedup = d["decode_call_ms_full_window"], d["speedup_of_chunk_vs_one_call"]
    one = str(max(int(c) for c in ms))
    chunks = ", ".join(f"{c}: {ms[c]:.0f} ms ({speedup[c]:.2f}x)" for c in sorted(ms, key=int, reverse=True) if c != one)
    rates = d["matmul_gflops_per_s"]
    ffn = next(k for k in rates if k.startswith("ffn_"))
    return (
        f"Where the evaluation's time goes (`bench/results/{name}`, `python bench/bench_decode.py`; "
        f"{cpu.get('model', 'this CPU')}, {d['threads']} threads, load average "
        f"{d['machine']['load_average_1min_at_start']:.2f} at the start): one decode call of {d['contexts']} full "
        f"{d['context_length']}-step windows takes {ms[one]:.0f} ms in one call, and by chunk size {chunks}; the actions "
        f"are the same."
        + (f" At the default chunk size ({d['default_chunk_size']}) an evaluation's {d['episode_length']} calls take up to "
           f"{d['episode_length'] * ms[str(d['default_chunk_size'])] / 1000:.0f} s (the window is shorter in its first "
           f"{d['context_length'] - 1} steps)." if str(d.get("default_chunk_size")) in ms else "")
        + f" A {d['episode_length']}-step evaluation's decode calls do {d['gflop_per_evaluation']:.0f} GFLOP "
        f"(matrix multiplies and attention, counted by `torch.utils.flop_counter`). This CPU multiplies dense "
        f"matrices at {rates['square_2048']:.0f} GFLOP/s (2048 x 2048) and at {rates[ffn]:.0f} GFLOP/s in the "
        f"decoder's feed-forward shape, so the model alone cannot take less than "
        f"{d['model_seconds_floor_at_square_rate']:.1f} s in fp32 here, before layer norms, GELU, Python and the "
        f"environments."
    )


def training_precision(benchmark: str, b: dict) -> str:
    """What ``--trainer.precision bf16-mixed`` changed in zero-shot return, from bench/bench_bf16_training.py's JSON."""
    def per_seed(rows):
        return ", ".join(f"{r['mean_return']:.1f}" for r in sorted(rows, key=lambda r: r["seed"]))

    data = " ".join(b["fp32_runs"][0]["extra"].split()) or "the config's data"
    wall = b.get("wall_ratio_fp32_over_bf16")
    return (
        f"bf16 training on {benchmark} (`bench/results/bf16_training_{benchmark}.json`; `tgdt fit --config "
        f"conf/{benchmark}.yaml {data}` with seeds {', '.join(str(r['seed']) for r in b['fp32_runs'])}, 1 thread, "
        f"fp32 evaluation): zero-shot return {b['fp32_mean_std'][0]:.1f} +- {b['fp32_mean_std'][1]:.1f} trained in fp32 "
        f"({per_seed(b['fp32_runs'])}) against {b['bf16_mean_std'][0]:.1f} +- {b['bf16_mean_std'][1]:.1f} under "
        f"`--trainer.precision bf16-mixed` ({per_seed(b['bf16_runs'])}); the bf16 mean is "
        f"{'inside' if b['bf16_within_fp32_spread'] else 'outside'} the fp32 seeds' range"
        + (f"; the whole fit took {1 / wall:.2f}x the fp32 wall time." if wall else ".")
    )


def memory_table(memory: dict[str, dict]) -> str:
    """Peak resident memory of each benchmark's fit, from bench/bench_memory.py's JSONs."""
    lines = []
    for name, m in memory.items():
        machine = m["machine"]
        lines += [
            f"Peak resident memory (`bench/results/{name}`, revision {m['revision']}; {machine['processor']}, "
            f"{machine['cpu_count']} cores, {machine['threads']} thread): `tgdt fit --config conf/<benchmark>.yaml` "
            f"with {m['steps']} training steps and its two zero-shot evaluations (all test tasks x 50 episodes) "
            f"at steps {m['steps'] // 2} and {m['steps']}; the phases' peaks are sampled every 0.2 s.",
            "",
            "| benchmark | peak of the fit | start (Python, torch, MiniLM) | data loaded | training (text cache, steps) | each evaluation | wall |",
            "|---|---|---|---|---|---|---|",
        ]
        for benchmark, b in m["benchmarks"].items():
            p = b["peak_by_phase_mb"]
            evaluations = " / ".join(f"{v:.0f}" for v in b["evaluation_peaks_mb"])
            lines.append(f"| {benchmark} | **{b['peak_mb']:.0f} MB** | {p.get('start', 0):.0f} | {p.get('data', 0):.0f} | "
                         f"{p.get('training', 0):.0f} | {evaluations} | {b['wall_s'] / 60:.0f} min |")
        lines.append("")
    return "\n".join(lines).rstrip("\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--readme", action="store_true", help="write the section into README.md")
    args = parser.parse_args()
    speed = json.loads((REPO / "bench/results/cheetah_vel_cpu.json").read_text())
    results = REPO / "bench/results"
    bf16 = {p.stem.removeprefix("bf16_inference_"): json.loads(p.read_text())
            for p in sorted(results.glob("bf16_inference_*.json"))}
    memory = {p.name: json.loads(p.read_text()) for p in sorted(results.glob("memory_*.json"))}
    training = {p.stem.removeprefix("bf16_training_"): json.loads(p.read_text())
                for p in sorted(results.glob("bf16_training_*.json"))}
    others = {p.name: json.loads(p.read_text()) for p in sorted(results.glob("cheetah_vel_cpu_*.json"))}
    decode = {p.name: json.loads(p.read_text()) for p in sorted(results.glob("decode_*.json"))}
    text = section(speed, bf16, memory, training, others, decode)
    if not args.readme:
        print(text)
        return
    from tgdt.utils.io import fill_between_markers

    fill_between_markers(REPO / "README.md", "bench_report.py", text)


if __name__ == "__main__":
    main()
