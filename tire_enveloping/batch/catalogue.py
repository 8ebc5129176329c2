"""A catalogue of tyres: what each tyre's batch job reads, with which options, and its hash.

Two forms (``read_catalogue`` tells them apart):

* a **folder** with one sub-folder per tyre: ``<tyre>/start.yaml`` (the start tyre YAML),
  its bags (``.mcap`` files and rosbag2 folders anywhere below it) and an optional
  ``<tyre>/options.yaml`` of per-tyre options; hidden folders and folders with neither a
  start YAML nor a bag are not tyres;
* a **manifest** YAML::

      defaults: {quick: true}            # optional: options of every tyre
      tyres:
        - name: tyre_017
          start: tyre_017/start.yaml       # relative to the manifest's folder
          bags: [tyre_017/*.mcap, tyre_017/extra_run]    # paths or globs
          options: {form: thesis, maxiter: 30}

Per-tyre options override the manifest's ``defaults``, which override the command line's.
A tyre whose start YAML or bags are missing is kept with its reason (a failed row, the rest
run); a malformed manifest or option is a :class:`BatchError` before anything runs.

The **content hash** of a tyre covers the bytes of its start YAML and of every bag (names and
contents; every file of a rosbag2 folder), its options and the batch format version: a rerun
skips a tyre whose hash matches the one stored beside its results.
"""

from __future__ import annotations

import dataclasses
import glob
import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from .errors import BatchError

FORMAT_VERSION = 1  # bump when a tyre's outputs change for the same inputs
START_NAMES = ("start.yaml", "start.yml")
OPTIONS_NAME = "options.yaml"
_NAME_OK = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
_STAGES = ("cam", "softening", "joint")


@dataclass(frozen=True)
class TyreOptions:
    """What a tyre's fit and diagnosis are run with (the ``fit`` / ``diagnose`` options)."""

    stages: tuple[str, ...] = _STAGES  # fit stages
    form: str = "nested"  # softening force law fitted
    offset: bool = False  # per-run force offset nuisance in the fit
    seed: int = 0  # fit and diagnosis seed
    maxiter: int = 60  # DE generations per fit stage
    quick: bool = False  # diagnosis: a first look
    effects: tuple[str, ...] | None = None  # diagnosis candidates (None: every registered effect)
    strict: bool = False  # a truncated bag is an error
    diagnose: bool = True  # diagnose the fitted tyre

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["stages"] = list(self.stages)
        d["effects"] = None if self.effects is None else list(self.effects)
        return d

    def updated(self, values: Mapping[str, Any], where: str) -> "TyreOptions":
        """These options with ``values`` (a YAML mapping) applied; errors name ``where``."""
        if not isinstance(values, Mapping):
            raise BatchError(f"{where}: options must be a mapping, not {type(values).__name__}")
        known = {f.name for f in dataclasses.fields(self)}
        changes: dict[str, Any] = {}
        for key, v in values.items():
            if key not in known:
                raise BatchError(f"{where}: unknown option '{key}' (known: {', '.join(sorted(known))})")
            changes[key] = _coerce(key, v, where)
        return dataclasses.replace(self, **changes)


def _names(v: Any, key: str, where: str) -> tuple[str, ...]:
    items = v.split(",") if isinstance(v, str) else v
    if not isinstance(items, (list, tuple)) or not all(isinstance(s, str) for s in items):
        raise BatchError(f"{where}: option '{key}' must be a comma-separated string or a list of names")
    return tuple(s.strip() for s in items if s.strip())


def _coerce(key: str, v: Any, where: str) -> Any:
    if key in ("offset", "quick", "strict", "diagnose"):
        if not isinstance(v, bool):
            raise BatchError(f"{where}: option '{key}' must be true or false, not {v!r}")
        return v
    if key in ("seed", "maxiter"):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise BatchError(f"{where}: option '{key}' must be a non-negative integer, not {v!r}")
        return v
    if key == "form":
        if v not in ("nested", "thesis"):
            raise BatchError(f"{where}: option 'form' must be nested or thesis, not {v!r}")
        return v
    if key == "stages":
        stages = _names(v, key, where)
        bad = [s for s in stages if s not in _STAGES]
        if bad or not stages:
            raise BatchError(
                f"{where}: unknown fit stage(s) {', '.join(bad) or '(none given)'} (known: {', '.join(_STAGES)})"
            )
        return stages
    if key == "effects":
        return None if v is None else _names(v, key, where)
    raise AssertionError(key)  # pragma: no cover - every field is handled above


@dataclass(frozen=True)
class TyreJob:
    """One tyre: its name, inputs, options and content hash (``problem``: why it cannot run)."""

    name: str
    start: Path
    bags: tuple[Path, ...]
    options: TyreOptions
    source: str  # where the tyre was declared (folder or manifest entry)
    problem: str | None = None  # a reason it fails before running (missing start YAML, ...)
    digest: str = ""  # content hash (see the module doc)

    @property
    def inputs(self) -> list[Path]:
        return [self.start, *self.bags]


@dataclass
class Catalogue:
    path: Path
    kind: str  # 'folder' or 'manifest'
    tyres: list[TyreJob] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


# ----------------------------------------------------------------------------- reading


def _is_rosbag2_dir(p: Path) -> bool:
    return p.is_dir() and (p / "metadata.yaml").is_file()


def _find_bags(folder: Path) -> list[Path]:
    """``.mcap`` files and rosbag2 folders below ``folder`` (not inside a rosbag2 folder), sorted."""
    out: list[Path] = []
    for p in sorted(folder.iterdir()):
        if p.name.startswith("."):
            continue
        if _is_rosbag2_dir(p):
            out.append(p)
        elif p.is_dir():
            out.extend(_find_bags(p))
        elif p.suffix == ".mcap" and p.is_file():
            out.append(p)
    return out


def _load_yaml(path: Path, what: str) -> Any:
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise BatchError(f"{path}: {what} is not valid YAML ({' '.join(str(e).split())})") from None


RESERVED = ("summary.csv", "index.html")  # the batch's own files in the output folder


def _check_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not _NAME_OK.match(name):
        raise BatchError(
            f"{where}: tyre name {name!r} must be letters, digits, '.', '_', '+', '-' "
            "(it names the tyre's output folder)"
        )
    if name in RESERVED:
        raise BatchError(f"{where}: tyre name {name!r} is the name of one of the batch's own outputs")
    return name


def _folder_catalogue(root: Path, defaults: TyreOptions) -> Catalogue:
    cat = Catalogue(root, "folder")
    for d in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))):
        start = next((d / n for n in START_NAMES if (d / n).is_file()), None)
        bags = tuple(_find_bags(d))
        if start is None and not bags:
            cat.notes.append(f"{d.name}: no start.yaml and no bag, not a tyre")
            continue
        name = _check_name(d.name, str(d))
        opts = defaults
        if (d / OPTIONS_NAME).is_file():
            opts = defaults.updated(_load_yaml(d / OPTIONS_NAME, "options") or {}, str(d / OPTIONS_NAME))
        problem = None
        if start is None:
            problem = f"no start YAML ({START_NAMES[0]}) in {d}"
        elif not bags:
            problem = f"no bag (.mcap file or rosbag2 folder) in {d}"
        cat.tyres.append(TyreJob(name, start or d / START_NAMES[0], bags, opts, str(d), problem))
    return cat


def _manifest_catalogue(path: Path, defaults: TyreOptions) -> Catalogue:
    doc = _load_yaml(path, "the manifest")
    if not isinstance(doc, Mapping) or not isinstance(doc.get("tyres"), list):
        raise BatchError(f"{path}: a manifest is a mapping with a list 'tyres' (each: name, start, bags, options)")
    unknown = sorted(set(doc) - {"defaults", "tyres"})
    if unknown:
        raise BatchError(f"{path}: unknown manifest key(s) {', '.join(unknown)} (known: defaults, tyres)")
    base = path.parent
    if doc.get("defaults") is not None:
        defaults = defaults.updated(doc["defaults"], f"{path}: defaults")
    cat = Catalogue(path, "manifest")
    for i, entry in enumerate(doc["tyres"]):
        where = f"{path}: tyres[{i}]"
        if not isinstance(entry, Mapping):
            raise BatchError(f"{where}: each tyre is a mapping with name, start, bags and optional options")
        bad = sorted(set(entry) - {"name", "start", "bags", "options"})
        if bad:
            raise BatchError(f"{where}: unknown key(s) {', '.join(bad)} (known: name, start, bags, options)")
        name = _check_name(entry.get("name"), where)
        where = f"{path}: tyre {name}"
        if not isinstance(entry.get("start"), str):
            raise BatchError(f"{where}: 'start' (the start tyre YAML's path) is required")
        patterns = entry.get("bags")
        if isinstance(patterns, str):
            patterns = [patterns]
        if not isinstance(patterns, list) or not patterns or not all(isinstance(s, str) for s in patterns):
            raise BatchError(f"{where}: 'bags' must be a path, a glob or a list of them")
        opts = defaults.updated(entry.get("options") or {}, where)
        start = (base / entry["start"]).resolve()
        bags: list[Path] = []
        problem = None
        for pat in patterns:
            full = str(base / pat)
            hits = (
                sorted(Path(h) for h in glob.glob(full))
                if glob.has_magic(pat)
                else ([Path(full)] if Path(full).exists() else [])
            )
            if not hits:
                problem = problem or f"no bag matches {pat} (in {base})"
            bags.extend(h.resolve() for h in hits)
        if not start.is_file():
            problem = f"start YAML {entry['start']} not found (in {base})"
        cat.tyres.append(TyreJob(name, start, tuple(dict.fromkeys(bags)), opts, where, problem))
    return cat


def read_catalogue(path: Path, defaults: TyreOptions = TyreOptions()) -> Catalogue:
    """The tyres of a catalogue folder or manifest YAML, each with its content hash."""
    path = Path(path)
    if path.is_dir():
        cat = _folder_catalogue(path.resolve(), defaults)
    elif path.is_file():
        cat = _manifest_catalogue(path.resolve(), defaults)
    else:
        raise BatchError(f"{path}: no such catalogue (a folder of tyre folders or a manifest YAML)")
    names = [t.name for t in cat.tyres]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise BatchError(f"{path}: tyre name(s) {', '.join(dup)} appear more than once")
    if not cat.tyres:
        raise BatchError(
            f"{path}: no tyre in the catalogue (a tyre is a folder with start.yaml and its bags, "
            "or an entry of a manifest's 'tyres')"
        )
    cat.tyres = [dataclasses.replace(t, digest=content_hash(t)) for t in cat.tyres]
    return cat


# ----------------------------------------------------------------------------- hashing


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _input_digest(path: Path) -> str | None:
    if path.is_file():
        return _file_digest(path)
    if path.is_dir():
        parts = [[str(p.relative_to(path)), _file_digest(p)] for p in sorted(path.rglob("*")) if p.is_file()]
        return hashlib.sha256(json.dumps(parts).encode()).hexdigest()
    return None


def content_hash(job: TyreJob) -> str:
    """SHA-256 over the tyre's inputs (names and bytes), options and FORMAT_VERSION."""
    blob = {
        "format": FORMAT_VERSION,
        "options": job.options.to_dict(),
        "start": _input_digest(job.start),
        "bags": [[b.name, _input_digest(b)] for b in job.bags],
        "problem": job.problem,
    }
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()
