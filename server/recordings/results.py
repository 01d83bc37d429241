"""The durable results of a run directory, which `houston eval` writes and the console's Review
tab reads: one JSON line per finished trial (results.jsonl), the run's run.json, and the folder
of its recordings.

```
DIR/
  run.json          the run's base seed; later commands into DIR must use the same
  results.jsonl     one record per finished trial: its spec, outcome, wall time, recording
  recordings/       one MCAP file per recorded trial (failures by default)
```
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from houston.core.errors import ConfigError
from houston.core.records import JsonlManifest

__all__ = ["RECORDINGS", "RECORD_FIELDS", "REPORT_RESULTS", "RESULTS", "RUN", "ResultStore", "read_run_json"]

RESULTS = "results.jsonl"
RUN = "run.json"
# The report's machine-readable half (`houston eval` writes it beside report.md): the tables and
# every trial's record.
REPORT_RESULTS = "results.json"
# What every trial's record carries (the report reads these of each); a results line without
# them is damaged: reported and skipped.
RECORD_FIELDS = (
    "key",
    "suite",
    "method",
    "config_id",
    "giver",
    "needle_id",
    "success",
    "handovers",
    "failure_mode",
)
RECORDINGS = "recordings"


class ResultStore:
    """The durable results of one run directory."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.manifest = JsonlManifest(self.out / RESULTS)

    def records(self) -> list[dict[str, Any]]:
        """Finished trials, first record per key (a duplicate could only come from a crash
        between two appends of one trial, and is ignored)."""
        seen: dict[str, dict[str, Any]] = {}
        for r in self.manifest.entries(required=RECORD_FIELDS):
            seen.setdefault(r["key"], r)
        return list(seen.values())

    def done_keys(self) -> set[str]:
        return {r["key"] for r in self.records()}

    def append(self, record: dict[str, Any]) -> None:
        self.manifest.append(record)


def read_run_json(path: Path) -> dict[str, Any]:
    """A run's run.json; ConfigError naming it if it is damaged."""
    try:
        data = json.loads(Path(path).read_bytes().decode("utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        kind = exc.__class__.__name__
        raise ConfigError(f"{path} is damaged ({kind}); move it away or use another --out") from None
    if not isinstance(data, dict) or not isinstance(data.get("sessions", []), list):
        raise ConfigError(f"{path} is damaged (not a run's record); move it away or use another --out")
    data.setdefault("sessions", [])
    return data
