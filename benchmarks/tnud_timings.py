"""TNUD's Table 4 steps timed in one process, beside the paper's (Intel i7-3770).

    PYTHONPATH=src .venv/bin/python benchmarks/tnud_timings.py [--train 400]
        [--repeats 3] [--threads 0,1]

Calls :func:`trav_nets.eval.tnud.measure_timings` (the function ``evaluate.py``'s
TNUD experiments use) on a 1080 x 1920 frame (scikit-image's coffee photo resized up,
bicubic), 256 patches of 64 x 64 cut from it, a random 340-sample window, and two GPs
(uniform / non-uniform) fitted on ``--train`` random SFTA vectors each. Each step: the
best of ``--repeats`` wall times, ms, at every ``--threads`` entry (0 = torch's default),
and the ratio paper / ours (above 1: ours is faster). The GP prediction depends on the
training size (the paper's GPs had 1956 and 368 samples), so ``--train`` matters there. The
last line gives all steps at the first ``--threads`` entry against one thread, the
reference measured in the same run.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import skimage.data
import torch
import torch.nn.functional as F

from trav_nets.eval.tnud import PAPER_TABLE4_MS, fit_tnud_gps, measure_timings


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--train", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="0,1", help="torch thread counts, 0 = default")
    args = ap.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    default_threads = torch.get_num_threads()
    im = torch.from_numpy(np.ascontiguousarray(skimage.data.coffee().transpose(2, 0, 1)))[None]
    frame = F.interpolate(im.float(), size=(1080, 1920), mode="bicubic", align_corners=False)
    frame = frame.clamp(0, 255).round().to(torch.uint8)
    patches = frame[0].unfold(1, 64, 64).unfold(2, 64, 64).reshape(3, -1, 64, 64)
    patches = patches.permute(1, 0, 2, 3)[:256].contiguous()
    g = torch.Generator().manual_seed(0)
    n = args.train
    x = torch.randn(2 * n, 16, generator=g, dtype=torch.float64)
    y = torch.randn(2 * n, generator=g, dtype=torch.float64)
    uniform = torch.arange(2 * n) < n
    gps = fit_tnud_gps(x, y, uniform, gp_kwargs={"restarts": 1})
    window = torch.randn(1, 1, 340, generator=g, dtype=torch.float64)
    rows = {}
    for t in threads:
        torch.set_num_threads(t or default_threads)
        rows[t] = measure_timings(frame, patches, window, gps, x[:1], args.repeats)
    torch.set_num_threads(default_threads)
    print(
        f"TNUD Table 4 steps, best of {args.repeats}; GPs on {n} samples each; torch "
        f"{torch.__version__}, default threads {default_threads}"
    )
    names = [f"ours {t or default_threads} thr ms" for t in threads]
    print(f"{'step':62s} {'paper ms':>9s} " + " ".join(f"{h:>15s}" for h in names)
          + " " + " ".join(f"{'paper/ours ' + str(t or default_threads):>14s}" for t in threads))  # fmt: skip
    for key, (what, paper) in PAPER_TABLE4_MS.items():
        ours = [rows[t][key] for t in threads]
        print(f"{what:62s} {paper:9.3f} " + " ".join(f"{v:15.3f}" for v in ours)
              + " " + " ".join(f"{paper / v:13.1f}x" for v in ours))  # fmt: skip
    # the reference measured here: the same steps on one thread (the paper's is another machine)
    ref = 1 if 1 in rows else threads[-1]
    first = threads[0]
    total = {t: sum(rows[t][k] for k in PAPER_TABLE4_MS if k != "sfta_batched") for t in rows}
    print(
        f"all steps (one SFTA patch): {total[first]:.1f} ms at {first or default_threads} "
        f"thread(s), {total[ref]:.1f} ms at {ref or default_threads}: "
        f"{total[first] / total[ref]:.2f}x the time"
    )
    print("SUMMARY " + json.dumps({  # one line for benchmarks/run_all.py
        "figure": f"Table 4 steps, {first or default_threads} thread(s)",
        "value": total[first], "unit": "ms", "reference": f"{ref or default_threads} thread(s)",
        "ratio": total[first] / total[ref],
    }))  # fmt: skip


if __name__ == "__main__":
    main()
