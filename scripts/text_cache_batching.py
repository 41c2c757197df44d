"""Does a description's cached text encoding depend on the texts it was encoded beside? (It does, slightly.)

    python scripts/text_cache_batching.py --model ant_dir-medium --out results/diagnostics/text_cache_batching.json

The frozen MiniLM encodes descriptions in padded batches (``PretrainedTextEncoder.precompute``) and the
cache keeps float16. Padding is masked out, so in exact arithmetic a text's token states do not depend
on its batch; in fp32 they move by ~1e-6 with the batch's length, and float16 rounding turns a few of
those into one-ulp steps (~5e-4). A fit encodes a test description in one batch, a later process
(``tgdt test``, ``tgdt adapt``) in another, so the same checkpoint and episode seeds can give slightly
different actions, which Ant's contacts amplify into different episodes. This measures it on a zoo
model's zero-shot test descriptions: each encoded alone against encoded in one batch with a longer text.
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="ant_dir-medium", help="a zoo model: its zero-shot test descriptions are measured")
    p.add_argument("--out", required=True)
    args = p.parse_args()
    import torch

    from tgdt.evaluation import write_result
    from tgdt.model.lightning import TGDTModule

    module = TGDTModule.from_pretrained(args.model)
    texts = [t.description for t in module.zero_shot_tasks()]
    encoder = module.text_encoder
    longest = max(texts, key=len) + " and more words" * 8  # a longer companion: the batch is padded to it
    rows = []
    with torch.no_grad():
        for text in texts:
            alone, mask = encoder._encode([text])
            beside, _ = encoder._encode([text, longest])
            n = int(mask[0].sum())
            a, b = alone[0, :n], beside[0, :n]
            rows.append({"tokens": n, "fp32_max_abs_difference": float((a - b).abs().max()),
                         "fp16_entries_differing": int((a.half() != b.half()).sum()), "entries": a.numel(),
                         "fp16_max_abs_difference": float((a.half().float() - b.half().float()).abs().max())})
    write_result({"model": args.model, "texts": len(rows), "per_text": rows,
                  "fp32_max_abs_difference": max(r["fp32_max_abs_difference"] for r in rows),
                  "fp16_share_differing": sum(r["fp16_entries_differing"] for r in rows) / sum(r["entries"] for r in rows)},
                 args.out)
    print(json.dumps({k: v for k, v in json.load(open(args.out)).items() if k != "per_text"}))


if __name__ == "__main__":
    main()
