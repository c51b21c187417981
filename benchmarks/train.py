"""Training throughput of the heightmap CNN on CPU and the share of step time spent waiting for data.

    python benchmarks/train.py [--threads 2] [--steps 60] [--batch-size 128]

Runs Lightning's fit on kinematic-rover data (built once in a temporary folder) and
times every training step: *data wait* is the time from the end of one batch to the start
of the next (the DataLoader fetch and Lightning's loop), *compute* the rest. The reference,
measured in the same run: the same model's bare steps (forward, loss, backward, Adam) on one
batch held in memory, without Lightning or the DataLoader.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F

from trav_nets.configs import load_group
from trav_nets.data_modules import HeightmapTraversalDataModule
from trav_nets.tasks import HeightmapTraversabilityTask


def bare_step_s(dm: HeightmapTraversalDataModule, steps: int) -> float:
    """Median time of a bare optimisation step of a fresh task on one in-memory batch."""
    x, y = next(iter(dm.train_dataloader()))
    task = HeightmapTraversabilityTask().train()
    opt = torch.optim.Adam(task.parameters(), lr=1e-3)
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        loss = F.binary_cross_entropy_with_logits(task(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return statistics.median(times[min(5, steps // 2) :])


class StepTimer(L.Callback):
    def __init__(self, skip: int = 5) -> None:
        self.skip = skip
        self.t_end: float | None = None
        self.waits: list[float] = []
        self.steps: list[float] = []
        self.t_start = 0.0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        now = time.perf_counter()
        if self.t_end is not None and batch_idx > 0:
            self.waits.append(now - self.t_end)
        self.t_start = now

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        now = time.perf_counter()
        if batch_idx > 0:
            self.steps.append(now - self.t_start)
        self.t_end = now


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--batch-size", type=int, default=128)
    ap.add_argument("--num-workers", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    tmp = Path(tempfile.mkdtemp())
    simulate = {
        "recordings": 4,
        "seed": 0,
        "world": load_group("world", "heightmap_mix"),
        "robot": load_group("robot", "pioneer3at"),
        "driver": load_group("driver", "straight_segments"),
        "progress": False,
    }
    dm = HeightmapTraversalDataModule(
        recordings_dir=str(tmp / "rec"),
        source="kinematic",
        generate=True,  # into the temporary folder
        simulate=simulate,
        cache_dir=str(tmp / "cache"),
        val_worlds=1,
        test_worlds=1,
        batch_size=args.batch_size,
        num_workers=args.num_workers,
    )
    t0 = time.perf_counter()
    dm.prepare_data()
    dm.setup("fit")
    t_build = time.perf_counter() - t0
    task = HeightmapTraversabilityTask()
    timer = StepTimer()
    trainer = L.Trainer(
        accelerator="cpu",
        max_steps=args.steps,
        limit_val_batches=0,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[timer],
    )
    trainer.fit(task, datamodule=dm)
    step = statistics.mean(timer.steps)
    wait = statistics.mean(timer.waits)
    print(
        f"data: {len(dm.datasets['train'])} training patches (60 x 60 at 2 cm), built in {t_build:.1f} s"
    )
    print(
        f"torch threads: {args.threads}, batch size: {args.batch_size}, workers: {args.num_workers}, steps: {args.steps}"
    )
    print("| figure | value |")
    print("|---|---|")
    print(f"| training throughput | {args.batch_size / (step + wait):.0f} samples/s |")
    print(f"| compute per step | {1000 * step:.1f} ms |")
    print(f"| data wait per step | {1000 * wait:.2f} ms |")
    print(f"| data wait fraction | {wait / (step + wait):.1%} (target < 10%) |")
    bare = bare_step_s(dm, args.steps)
    print(f"| bare step, one batch in memory (reference) | {1000 * bare:.1f} ms |")
    print(f"| Lightning step (compute + wait) / bare step | {(step + wait) / bare:.2f} |")
    print("SUMMARY " + json.dumps({  # one line for benchmarks/run_all.py
        "figure": f"heightmap CNN training, batch {args.batch_size}",
        "value": args.batch_size / (step + wait), "unit": "samples/s",
        "reference": "bare steps on one batch", "ratio": bare / (step + wait),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
