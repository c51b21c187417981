"""What makes a recording "already done": the config that generated it, and its validity.

Every simulated recording stores, in recording.json ``meta.generator``, the full config that
determines its bytes (world, robot, driver, duration, camera, lighting, physics, seed and
index), that config's SHA-1 and the trav_nets version. ``simulate_recordings`` skips a
recording only when the stored hash equals the one this run would write and the recording
validates; ``existing_state`` says which of the other cases holds and why.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

import trav_nets
from trav_nets.configs import load_robot_config, to_plain
from trav_nets.recordings import validate_recording
from trav_nets.recordings.format import RECORDING_JSON, to_jsonable
from trav_nets.recordings.writer import writer_folders
from trav_nets.sim.drivers import driver_defaults
from trav_nets.sim.model import ModelOptions
from trav_nets.sim.terrain import World, load_world_config
from trav_nets.sim.world_config import resolve_world_config

log = logging.getLogger(__name__)

# states of a recording folder this run would write
MISSING, COMPLETE, OTHER_CONFIG, DAMAGED, NOT_A_RECORDING = (
    "missing",
    "complete",
    "made with another config",
    "damaged",
    "not a recording",
)


class OutputConflictError(FileExistsError):
    """The output folder holds, under the names this run would write, recordings of another
    config, damaged recordings or folders that are not recordings."""


def data_set_config(
    *,
    seed: int,
    world: str | Mapping[str, Any] | World,
    robot: str | Mapping[str, Any],
    driver: Mapping[str, Any],
    duration_s: float,
    camera: bool,
    lighting: str,
    recordings_per_world: int,
    physics: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The index-independent part of the generating config, with every default filled in
    (world config resolved, the whole robot config, the driver's defaults, all physics options).

    A ``World`` object enters with its config, seed and a hash of its arrays and obstacles.
    """
    if isinstance(world, World):
        world_part = {
            "name": world.name,
            "seed": int(world.seed),
            "config": to_jsonable(world.config),
            "arrays_sha1": _world_arrays_sha1(world),
        }
    else:
        cfg = load_world_config(world) if isinstance(world, str) else to_plain(world)
        world_part = {"name": str(cfg.get("name", "world")), "config": resolve_world_config(cfg)}
    driver_cfg = to_plain(driver)
    return to_jsonable(
        {
            "world": world_part,
            "robot": load_robot_config(robot),
            "driver": {**driver_defaults(str(driver_cfg.get("type"))), **driver_cfg},
            "duration_s": float(duration_s),
            "camera": bool(camera),
            "lighting": str(lighting),
            "physics": dataclasses.asdict(ModelOptions.from_config(physics)),
            "seed": int(seed),
            "recordings_per_world": int(recordings_per_world),
        }
    )


def recording_config(base: Mapping[str, Any], index: int, world_seed: int) -> dict[str, Any]:
    """The generating config of recording ``index``: ``base`` plus the index and world seed."""
    cfg = json.loads(json.dumps(base))  # a deep copy of plain JSON
    cfg["world"].setdefault("seed", int(world_seed))
    cfg["index"] = int(index)
    return cfg


def config_sha1(cfg: Mapping[str, Any]) -> str:
    """SHA-1 of the canonical JSON of ``cfg`` (keys sorted; 5 and 5.0 hash alike)."""
    text = json.dumps(_canonical(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode("utf-8")).hexdigest()


def generator_meta(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """recording.json ``meta.generator``: the config's hash, the trav_nets version, the config."""
    return {
        "config_sha1": config_sha1(cfg),
        "trav_nets_version": trav_nets.__version__,
        "config": dict(cfg),
    }


def config_differences(on_disk: Any, expected: Any, limit: int = 6) -> list[str]:
    """``key: <on disk> -> <this run>`` for each dotted key whose value differs (lists compared
    whole), at most ``limit`` of them plus a count of the rest."""
    a, b = _flatten(_canonical(on_disk)), _flatten(_canonical(expected))
    keys = sorted(k for k in set(a) | set(b) if a.get(k, _ABSENT) != b.get(k, _ABSENT))
    lines = [f"{k}: {_show(a.get(k, _ABSENT))} -> {_show(b.get(k, _ABSENT))}" for k in keys]
    if len(lines) > limit:
        lines = lines[:limit] + [f"... and {len(lines) - limit} more key(s)"]
    return lines


def existing_state(path: Path, expected: Mapping[str, Any], expected_sha1: str) -> tuple[str, str]:
    """(state, why) of the folder a recording would be written to: ``MISSING``, ``COMPLETE``
    (same config hash and valid), ``OTHER_CONFIG``, ``DAMAGED`` or ``NOT_A_RECORDING``."""
    if not path.exists() and not path.is_symlink():
        return MISSING, ""
    if not (path / RECORDING_JSON).is_file():
        return NOT_A_RECORDING, f"{path} exists but has no {RECORDING_JSON}"
    try:
        rec_json = json.loads((path / RECORDING_JSON).read_text(encoding="utf-8"))
        generator = rec_json.get("meta", {}).get("generator")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
        return DAMAGED, f"{RECORDING_JSON} unreadable ({e})"
    if not isinstance(generator, dict) or "config_sha1" not in generator:
        return OTHER_CONFIG, (
            f"its {RECORDING_JSON} has no meta.generator.config_sha1 (written before trav_nets "
            "stored the generating config), so it cannot be shown to match this run"
        )
    if generator["config_sha1"] != expected_sha1:
        diff = config_differences(generator.get("config", {}), expected)
        shown = "; ".join(diff) if diff else "the stored config is missing or edited"
        return OTHER_CONFIG, f"on disk -> this run: {shown}"
    problems = validate_recording(path, decode_frames=False, raise_on_error=False)
    if problems:
        more = f" (+{len(problems) - 3} more)" if len(problems) > 3 else ""
        return DAMAGED, "; ".join(problems[:3]) + more
    return COMPLETE, ""


def remove_stale_writer_folders(out_dir: Path) -> tuple[int, int]:
    """Remove the ``.tmp-*`` / ``.old-*`` folders of writers that died on this host (a killed
    run); report, and keep, those whose writer may still be running. Returns (count, bytes)
    removed."""
    folders = writer_folders(out_dir)
    stale = [f for f in folders if f.stale]
    for f in stale:
        shutil.rmtree(f.path, ignore_errors=True)
    if stale:
        size = sum(f.size_bytes for f in stale)
        pids = sorted({f.pid for f in stale})
        log.warning(
            "removed %d stale temporary folder(s) (%s) left in %s by writers no longer "
            "running (pids %s)",
            len(stale),
            _megabytes(size),
            out_dir,
            ", ".join(map(str, pids)),
        )
    kept = [f for f in folders if not f.stale]
    if kept:
        log.warning(
            "kept %d temporary folder(s) (%s) in %s whose writer may still be running "
            "(a live pid, another host or no pid in the name): %s",
            len(kept),
            _megabytes(sum(f.size_bytes for f in kept)),
            out_dir,
            ", ".join(f.path.name for f in kept[:5]) + (" ..." if len(kept) > 5 else ""),
        )
    return len(stale), sum(f.size_bytes for f in stale)


def conflict_message(out_dir: Path, conflicts: list[tuple[str, str, str]]) -> str:
    """The error for recordings this run would write that are there in another form."""
    shown = [f"  {name}: {state}: {why}" for name, state, why in conflicts[:10]]
    if len(conflicts) > 10:
        shown.append(f"  ... and {len(conflicts) - 10} more")
    return (
        f"{out_dir} holds {len(conflicts)} recording folder(s) that this run would write but "
        "that are not complete recordings of this config:\n" + "\n".join(shown) + "\n"
        "Write into another folder (out=), or pass overwrite=True (simulate.py overwrite=true) "
        "to re-simulate these; complete recordings of this config and every other folder are "
        "left as they are."
    )


_ABSENT = object()


def _canonical(obj: Any) -> Any:
    """Plain JSON with integral floats as ints, so that 5 and 5.0 compare and hash equal."""
    obj = to_jsonable(obj)
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_canonical(v) for v in obj]
    if isinstance(obj, float) and obj.is_integer():
        return int(obj)
    return obj


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, dict) and obj:
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1] if prefix else "<config>": obj}


def _show(value: Any) -> str:
    if value is _ABSENT:
        return "(absent)"
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _world_arrays_sha1(world: World) -> str:
    h = hashlib.sha1()
    for a in (world.heights, world.heights_macro, world.class_map, world.obstacle_map):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(json.dumps(to_jsonable([dataclasses.asdict(o) for o in world.obstacles])).encode())
    return h.hexdigest()


def _megabytes(n: int) -> str:
    return f"{n / 1e6:.1f} MB"
