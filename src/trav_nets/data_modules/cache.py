"""Built datasets cached under a fingerprint of everything they were built from.

A data module lists the files of each recording its labels and inputs read (e.g.
``recording.json``, ``streams/pose.csv``, ``truth/world.npz``) and the config that shapes
them. :func:`fingerprint` hashes the *content* of those files (not names, sizes or
times: a value edited in place changes the key) together with that config;
:class:`DatasetCache` stores the built tensors as ``<prefix>_<key>.pt`` with a manifest
``<prefix>_<key>.json`` (the fingerprint). On a miss it compares the new fingerprint with
the newest manifest built from the same folder and logs what changed, so the log says
why a dataset is rebuilt. Writes go to a temporary file in the same folder, then rename.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from trav_nets.atomic import write_json

log = logging.getLogger(__name__)

_CHUNK = 1 << 20


def file_sha1(path: Path) -> str:
    """SHA-1 of a file's bytes."""
    h = hashlib.sha1()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def fingerprint(
    recordings: list[Path],
    files_of: Callable[[Path], list[str]],
    config: dict[str, Any],
    version: int,
) -> dict[str, Any]:
    """What a dataset built from ``recordings`` depends on.

    Args:
        recordings: recording folders, in dataset order.
        files_of: the paths inside a recording that the build reads (a missing one counts
            as missing, so a file appearing later changes the key too).
        config: the settings that shape labels and inputs (JSON-serialisable).
        version: the builder's version (bumped when its output changes for the same input).
    """
    recs = {}
    for path in recordings:
        recs[path.name] = {
            f: (file_sha1(path / f) if (path / f).is_file() else None) for f in files_of(path)
        }
    return {"version": version, "config": config, "recordings": recs}


def fingerprint_key(fp: dict[str, Any]) -> str:
    return hashlib.sha1(json.dumps(fp, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Human-readable list of what changed between two fingerprints."""
    out = []
    if old.get("version") != new.get("version"):
        out.append(f"builder version {old.get('version')} -> {new.get('version')}")
    for key in sorted(set(old.get("config", {})) | set(new.get("config", {}))):
        a, b = old.get("config", {}).get(key), new.get("config", {}).get(key)
        if a != b:
            out.append(f"config {key}: {a!r} -> {b!r}")
    old_r, new_r = old.get("recordings", {}), new.get("recordings", {})
    out += [f"recording '{n}' added" for n in sorted(set(new_r) - set(old_r))]
    out += [f"recording '{n}' removed" for n in sorted(set(old_r) - set(new_r))]
    for name in sorted(set(old_r) & set(new_r)):
        changed = [f for f in new_r[name] if old_r[name].get(f) != new_r[name][f]]
        if changed:
            out.append(f"recording '{name}': {', '.join(changed)} changed")
    return out


class DatasetCache:
    """``<cache_dir>/<prefix>_<key>.pt`` files with their fingerprints beside them.

    Args:
        cache_dir: the folder (created on first save).
        prefix: dataset kind, e.g. "heightmap".
        source: the recordings folder (stored in the manifest to explain misses).
    """

    def __init__(self, cache_dir: str | Path, prefix: str, source: Path) -> None:
        self.dir = Path(cache_dir)
        self.prefix = prefix
        self.source = str(Path(source).resolve())

    def path(self, key: str) -> Path:
        return self.dir / f"{self.prefix}_{key}.pt"

    def load(self, fp: dict[str, Any]) -> dict[str, Any] | None:
        """The cached dataset of fingerprint ``fp``, or None (and the reason logged)."""
        key = fingerprint_key(fp)
        path = self.path(key)
        if path.is_file():
            log.info("loading cached %s dataset %s", self.prefix, path)
            return torch.load(path, weights_only=True)
        self._explain_miss(fp)
        return None

    def save(self, fp: dict[str, Any], data: dict[str, Any]) -> Path:
        """Store ``data`` under ``fp`` (tensors file first, then its manifest)."""
        path = self.path(fingerprint_key(fp))
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
        try:
            torch.save(data, tmp)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        write_json(path.with_suffix(".json"), {"source": self.source, "fingerprint": fp})
        log.info("cached %s dataset in %s", self.prefix, path)
        return path

    def _explain_miss(self, fp: dict[str, Any]) -> None:
        manifests = sorted(
            self.dir.glob(f"{self.prefix}_*.json"), key=lambda p: p.stat().st_mtime, reverse=True
        )
        for m in manifests:
            try:
                stored = json.loads(m.read_text())
            except (OSError, ValueError):
                continue
            if stored.get("source") == self.source:
                why = _differences(stored.get("fingerprint", {}), fp)
                log.info(
                    "rebuilding the %s dataset of %s (cache %s does not match: %s)",
                    self.prefix,
                    self.source,
                    m.stem,
                    "; ".join(why) or "unknown change",
                )
                return
        log.info("building the %s dataset of %s (not cached yet)", self.prefix, self.source)


__all__ = ["DatasetCache", "file_sha1", "fingerprint", "fingerprint_key"]


def load_or_build(
    cache_dir: str | Path | None,
    prefix: str,
    source: Path,
    fp: dict[str, Any],
    build: Callable[[], dict[str, Any]],
) -> dict[str, Any]:
    """The dataset of fingerprint ``fp``: from ``cache_dir`` when it holds it, else
    ``build()`` (and saved there); with its ``cache_key``. ``cache_dir`` None: no cache.

    Args:
        cache_dir: the cache folder, or None.
        prefix: the data config's name (the files' prefix).
        source: the recordings folder it is built from (named in the log).
        fp: :func:`fingerprint` of the recordings and settings.
        build: makes the dataset on a miss.
    """
    cache = DatasetCache(cache_dir, prefix, source) if cache_dir else None
    data = cache.load(fp) if cache is not None else None
    if data is None:
        data = build()
        if cache is not None:
            cache.save(fp, data)
    data["cache_key"] = fingerprint_key(fp)
    return data
