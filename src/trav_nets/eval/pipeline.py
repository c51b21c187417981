"""What ``evaluate.py`` does: reload a model, recompute the test table, draw figures and maps."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import lightning as L
import matplotlib.pyplot as plt
import numpy as np
import torch
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from trav_nets.atomic import write_json, write_text
from trav_nets.eval.compare import compare_on_statistics, table_markdown
from trav_nets.eval.figures import confusion_figure, patch_grid_figure, roc_figure
from trav_nets.eval.metrics import binary_metrics
from trav_nets.export.exporter import load_predictor
from trav_nets.features import heightmap_stats
from trav_nets.maps import oriented_traversability_maps
from trav_nets.maps.heightmap_io import load_heightmap_image
from trav_nets.maps.render import save_map_outputs

log = logging.getLogger(__name__)


def _run_config(path: Path) -> DictConfig | None:
    for d in (path.parent, path.parent.parent):
        if (d / "config.yaml").is_file():
            return OmegaConf.load(d / "config.yaml")
    return None


def load_model(cfg: DictConfig) -> tuple[str, Any, Any, DictConfig | None]:
    """("checkpoint", task, predictor, run config) or ("predictor", None, module, run config)."""
    if cfg.get("ckpt_path"):
        path = Path(cfg.ckpt_path)
        if not path.is_file():
            raise FileNotFoundError(f"ckpt_path={path}: no such checkpoint")
        run_cfg = _run_config(path)
        if run_cfg is None:
            raise FileNotFoundError(
                f"ckpt_path={path}: no config.yaml of its training run next to checkpoints/"
            )
        cls = get_class(run_cfg.model._target_)
        task = cls.load_from_checkpoint(path, map_location="cpu", weights_only=False)
        task.eval()
        return "checkpoint", task, task.build_predictor(), run_cfg
    if cfg.get("predictor_path"):
        path = Path(cfg.predictor_path)
        if not path.is_file():
            raise FileNotFoundError(f"predictor_path={path}: no such file")
        module, meta = load_predictor(path)
        return "predictor", None, (module, meta), _run_config(path)
    raise ValueError("evaluate.py: give ckpt_path=<.ckpt> or predictor_path=<.ts|.pt2>")


def _data_config(cfg: DictConfig, run_cfg: DictConfig | None) -> DictConfig | None:
    data = cfg.get("data") or (run_cfg.data if run_cfg is not None else None)
    if data is None:
        return None
    data = OmegaConf.create(OmegaConf.to_container(data, resolve=False))
    if cfg.get("recordings_dir"):
        data.recordings_dir = str(cfg.recordings_dir)
        data.test_all_maps = True
    data.batch_size = int(cfg.get("batch_size", data.get("batch_size", 256)))
    return data


@torch.no_grad()
def _predict(fn: Any, x: torch.Tensor, batch: int = 1024) -> torch.Tensor:
    return (
        torch.cat([fn(x[a : a + batch]) for a in range(0, len(x), batch)])
        if len(x)
        else torch.zeros(0)
    )


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Metrics, Table 5, figures and maps into ``cfg.paths.output_dir``; returns the metrics."""
    L.seed_everything(int(cfg.get("seed", 0)), workers=True)
    out = Path(cfg.paths.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    kind, task, predictor, run_cfg = load_model(cfg)
    meta = predictor[1] if kind == "predictor" else None
    pred_fn = predictor[0] if kind == "predictor" else predictor
    name = (meta or {}).get("model") or (
        run_cfg.model.get("net") or run_cfg.model.get("learner") if run_cfg else "model"
    )
    results: dict[str, Any] = {"source": str(cfg.get("ckpt_path") or cfg.get("predictor_path"))}

    test_split = cfg.get("test_split", "auto")
    if test_split == "auto":
        test_split = not (cfg.get("heightmap") or {}).get("path")
    data_cfg = _data_config(cfg, run_cfg) if test_split else None
    if test_split and data_cfg is None:
        raise ValueError(
            "evaluate.py: no data config (no training config.yaml found); pass data=... or recordings_dir="
        )
    if data_cfg is not None:
        if run_cfg is not None and "paths" in run_cfg:
            OmegaConf.set_struct(data_cfg, False)
        full = OmegaConf.merge(
            {"paths": run_cfg.paths if run_cfg is not None else cfg.paths}, {"data": data_cfg}
        )
        dm = instantiate(full.data)
        dm.prepare_data()
        dm.setup("test")
        test = dm.datasets["test"]
        x_test, y_test = test.patches.float(), test.labels
        if kind == "checkpoint":
            trainer = L.Trainer(
                accelerator="cpu",
                devices=1,
                logger=False,
                enable_checkpointing=False,
                enable_progress_bar=False,
                enable_model_summary=False,
            )
            trainer.test(task, datamodule=dm, verbose=False)
            results.update(
                {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("test/")}
            )
            p_test, _ = task.predictions("test")
        else:
            p_test = _predict(pred_fn, x_test)
            results.update(binary_metrics(p_test, y_test, prefix="test/"))
        results["data"] = dm.summary()
        rows = {
            f"{name} [{kind}]": {
                "auc": results["test/auc"],
                "acc": results["test/acc"],
                "bacc": results["test/bacc"],
            }
        }
        curves = {name: (p_test, y_test)}
        train = dm.datasets.get("train")
        if cfg.get("compare", True) and train is not None and len(train) > 0:
            res = float(data_cfg.patch_resolution_m)
            X_tr = heightmap_stats(train.patches.float(), res).double().numpy()
            X_te = heightmap_stats(x_test, res).double().numpy()
            rows.update(
                compare_on_statistics(
                    X_tr,
                    train.labels.numpy(),
                    X_te,
                    y_test.numpy(),
                    int(cfg.get("compare_max_train", 5000)),
                    int(cfg.get("seed", 0)),
                )
            )
        md = table_markdown(
            rows,
            f"Table 5 on held-out maps ({len(y_test)} test patches, {len(dm.splits['test'])} maps)",
        )
        write_text(out / "table.md", md)
        write_json(out / "table.json", rows)
        results["table"] = rows
        print(md)
        for fname, fig in (
            ("roc.png", roc_figure(curves)),
            ("confusion.png", confusion_figure(p_test, y_test)),
            (
                "patches.png",
                patch_grid_figure(
                    x_test[:24],
                    y_test[:24],
                    p_test[:24],
                    resolution_m=float(data_cfg.patch_resolution_m),
                ),
            ),
        ):
            fig.savefig(out / fname, dpi=110, bbox_inches="tight")
            plt.close(fig)
        for i, map_name in enumerate(dm.map_names("test")[: int(cfg.get("maps", 1))]):
            heights, res, origin = dm.heightmap("test", i)
            maps = oriented_traversability_maps(
                pred_fn, heights, res, origin, int(cfg.headings), meta=meta
            )
            save_map_outputs(heights, res, origin, maps, out / "maps", map_name)

    hm = cfg.get("heightmap") or {}
    if hm.get("path"):
        paths = sorted(Path(hm.path).glob("*.png")) if Path(hm.path).is_dir() else [Path(hm.path)]
        results["heightmaps"] = {}
        for p in paths:
            heights, res = load_heightmap_image(p, hm.get("size_m"), hm.get("height_range_m"))
            maps = oriented_traversability_maps(
                pred_fn, heights, res, (0.0, 0.0), int(cfg.headings), meta=meta
            )
            files = save_map_outputs(heights, res, (0.0, 0.0), maps, out / "maps", p.stem)
            known = maps.minimum[np.isfinite(maps.minimum)]  # NaN: too close to the map edge
            frac = float((known >= 0.5).mean()) if known.size else float("nan")
            results["heightmaps"][p.name] = {
                "resolution_m": res,
                "traversable_fraction_min": frac,
                "files": [str(f) for f in files],
            }
            print(
                f"{p.name}: {heights.shape[1]}x{heights.shape[0]} cells at {res:.4f} m; "
                f"{frac:.1%} traversable in every heading -> {files[1]}"
            )
    write_json(out / "metrics.json", results)
    return results
