"""Reading stored run folders ``<experiment>/<method>/seed-<n>/`` (tables and plots)."""
from __future__ import annotations

import csv
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from foundation.config import from_dict, to_dict
from foundation.errors import StoredRunsError
from foundation.paths import ROOT_VARIABLE, reads_package_data
from hiqarl.methods import METHODS

METHOD_ORDER = ("static", "random", "rarl", "hiqarl")
CALIBRATION_DIR = "calibration"
"""Where an experiment keeps its calibration protagonists' outcomes:
``<experiment>/calibration/<name>/benchmark.json``."""
CALIBRATION_LABELS = {"straight": "Straight walker (scripted)", "swerve": "Swerver (scripted)"}
"""The calibration protagonists (:mod:`agents.scripted_navigator`), by name, as tables print
them."""
LABELS = {"static": "Static", "random": "Random", "rarl": "RARL", "hiqarl": "Hi-QARL (ours)"}


def seed_of(run: Path) -> int:
    """The seed of a run folder ``seed-<n>``."""
    return int(Path(run).name.removeprefix("seed-"))


def run_folders(group: Path) -> dict[str, list[Path]]:
    """Finished run folders (those with ``done.json``) per method, sorted by seed, of one
    experiment; unfinished ones (still training, or stopped) are named in one line on stderr and
    left out, so that a table or a figure never mixes a partial training log in."""
    folders, left_out = finished_runs(group)
    if left_out:
        print(left_out, file=sys.stderr)
    return folders


def finished_runs(group: Path) -> tuple[dict[str, list[Path]], str]:
    """:func:`run_folders`' folders, and the line naming the unfinished runs left out ("" when
    none), for a caller that says it itself."""
    if not group.is_dir():
        raise StoredRunsError(f"{group} is not a results folder of an experiment" + (
            " (without a clone, experiments are read from ./runs; the paper's stored results "
            f"are read from a clone: set {ROOT_VARIABLE} to one, or --runs-dir to its results)"
            if reads_package_data() else ""))
    out, unfinished = {}, []
    for m in METHOD_ORDER:
        runs = sorted((group / m).glob("seed-*"), key=seed_of)
        finished = [run for run in runs if (run / "done.json").is_file()]
        unfinished += [run for run in runs if run not in finished]
        if finished:
            out[m] = finished
    left_out = (f"leaving out {len(unfinished)} unfinished run(s) of {group} (no done.json): "
                + ", ".join(str(run.relative_to(group)) for run in unfinished)
                if unfinished else "")
    check_one_config(group, [r for runs in out.values() for r in runs])
    return out, left_out


def check_one_config(group: Path, runs: list[Path]) -> None:
    """All runs of an experiment must share their config up to method and seed, in every
    section their methods read (:attr:`hiqarl.methods.MethodSpec.unused_sections`)."""
    configs = {run: json.loads((run / "config.json").read_text()) for run in runs
               if (run / "config.json").exists()}
    keys = set().union(*configs.values()) - {"method", "seed"}
    seen: dict[str, tuple[Any, Path]] = {}  # section -> (value, first run that reads it)
    for run, config in configs.items():
        spec = METHODS.get(config.get("method"))
        unused = set(spec.unused_sections) if spec else set()
        for key in sorted(keys - unused):
            value = config.get(key)
            if key not in seen:
                seen[key] = (value, run)
            elif value != seen[key][0]:
                raise StoredRunsError(f"{group} holds runs of different configs: {run} differs "
                                      f"from {seen[key][1]} in {key!r} (beyond method and seed)")


def comparable_settings(stored: dict[str, Any] | None, config: type,
                        nested: dict[str, type] | None = None) -> dict[str, Any] | None:
    """Stored evaluation settings (``to_dict`` of a ``config`` instance, perhaps with other
    keys beside it) with that config's part completed as it ran: :func:`from_dict` gives fields
    added since the values the classes' ``STORED_WITHOUT`` name, so that the settings compare
    equal to the same settings made today. ``nested``: other keys that hold a config, by key,
    completed in the same way."""
    if not stored:
        return stored
    names = {f.name for f in dataclasses.fields(config)}
    own = from_dict(config, {k: v for k, v in stored.items() if k in names})
    parts = {key: to_dict(from_dict(cls, stored[key]))
             for key, cls in (nested or {}).items() if key in stored}
    return {**stored, **to_dict(own), **parts}


def calibration_results(group: Path, runs: dict[str, list[Path]] | None = None,
                        file: str = "benchmark.json", config: type | None = None,
                        nested: dict[str, type] | None = None) -> dict[str, dict[str, Any]]:
    """The stored outcomes (``file``) of the experiment's calibration protagonists, by name.
    With ``runs``, one evaluated with other settings than the runs' own ``file`` (apart from
    the calibration's gait; both compared as :func:`comparable_settings` of ``config``, the
    protocol's config class) is left out and named on stderr: a table or figure compares
    protagonists on one protocol only."""
    complete = ((lambda s: s) if config is None
                else (lambda s: comparable_settings(s, config, nested)))
    settings = set()
    for run in [r for method_runs in (runs or {}).values() for r in method_runs]:
        if (run / file).exists():
            stored = complete(json.loads((run / file).read_text()).get("settings"))
            if stored is not None:  # the calibration's gait, where a run's settings name it
                stored = {k: v for k, v in stored.items() if k != "locomotion_policy"}
                settings.add(json.dumps(stored, sort_keys=True))
    out = {}
    for name in CALIBRATION_LABELS:
        path = group / CALIBRATION_DIR / name / file
        if not path.exists():
            continue
        result = json.loads(path.read_text())
        own = dict(complete(result.get("settings")) or {})
        own.pop("locomotion_policy", None)
        if settings and json.dumps(own, sort_keys=True) not in settings:
            print(f"leaving out the calibration protagonist {name}: evaluated with other "
                  f"settings than the runs ({file})", file=sys.stderr)
            continue
        out[name] = result
    return out


def evaluated_with(folder: Path, file: str, settings: dict[str, Any], config: type,
                   nested: dict[str, type] | None = None) -> bool:
    """Whether ``folder/file`` holds outcomes played with ``settings``, the stored ones
    completed as :func:`comparable_settings` of ``config`` (and ``nested``): an evaluation
    already made is not made again."""
    stored = read_benchmark(Path(folder), file)
    return stored is not None and comparable_settings(
        stored.get("settings"), config, nested) == settings


def read_log(run: Path, text: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """A run's ``log.csv``, one dict per iteration: numbers (NaN where a cell is empty), and
    the columns named in ``text`` as they are written (e.g. ``spdl_status``)."""
    with open(run / "log.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: v if k in text else _number(v) for k, v in r.items()} for r in rows]


def read_benchmark(run: Path, file: str = "benchmark.json") -> dict[str, Any] | None:
    """A run's stored evaluation (``file``: benchmark.json, validation.json), None if absent."""
    path = run / file
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise StoredRunsError(f"{path} is corrupt ({err}); evaluate the run again with "
                              "launchers/evaluate.py --force") from None


def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return float("nan")
