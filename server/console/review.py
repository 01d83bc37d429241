"""Reviewing recorded trials in the console: pick a run (an evaluation run, or any folder of
.mcap recordings) and a trial (failures first), load its recording, move through it in time."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any

from houston.core.errors import ConfigError
from houston.server.recordings.reader import (
    Moment,
    Recording,
    failed_trials,
    read_verdict,
    recordings_in,
)
from houston.server.recordings.results import RESULTS

__all__ = ["ReviewSession", "outcome_text"]


def outcome_text(trial: dict[str, Any]) -> str:
    """A trial's verdict in words: "success", or "failure <mode> in <phase>"."""
    if trial.get("success"):
        return "success"
    return f"failure {trial.get('failure_mode') or '?'} in {trial.get('failure_phase') or '?'}"


class ReviewSession:
    """The review state: runs under `root`, the loaded recording and the time shown.

    A run is a folder under the root holding an evaluation's results.jsonl (its recorded trials
    come from there) or, without one, .mcap recordings directly (each file a trial, its verdict
    read from the recording); runs are named by their path relative to the root ("." for the
    root itself)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.recording: Recording | None = None
        self.trial: dict[str, Any] | None = None
        self.t_s = 0.0
        self._lock = threading.Lock()
        self._verdicts: dict[tuple[Path, int, int], dict[str, Any] | None] = {}

    def open(self, folder: Path | str) -> list[str]:
        """Look for runs under `folder` from now on; returns its runs. A folder that does not
        exist or holds no runs raises ConfigError naming it, and nothing changes."""
        text = str(folder).strip()
        if not text:
            raise ConfigError("Folder: name a folder to open")
        path = Path(text).expanduser()
        if not path.is_dir():
            raise ConfigError(f"{path}: no such folder")
        found = self._runs_under(path)
        if not found:
            raise ConfigError(f"{path}: no recorded runs there (no {RESULTS}, no .mcap recordings)")
        self.root = path
        return found

    def runs(self) -> list[str]:
        """Run folders under the root (relative names), newest first."""
        return self._runs_under(self.root) if self.root.is_dir() else []

    @staticmethod
    def _runs_under(root: Path) -> list[str]:
        evaluations: list[Path] = []
        bare: list[Path] = []
        for folder, dirs, files in os.walk(root):
            here = Path(folder)
            if RESULTS in files:
                evaluations.append(here)
            elif any(n.endswith(".mcap") and not n.startswith(".") for n in files + dirs):
                bare.append(here)
            dirs[:] = sorted(d for d in dirs if not d.startswith(".") and not d.endswith(".mcap"))
        bare = [b for b in bare if not any(e in b.parents for e in evaluations)]
        found = evaluations + bare
        found.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        return [str(p.relative_to(root)) for p in found]

    def trials(self, run: str) -> list[dict[str, Any]]:
        """Recorded trials of a run, failures first; each has at least `key`, `recording` (its
        path relative to the run folder) and the verdict's `success`, `failure_mode`,
        `failure_phase`."""
        folder = self.root / run
        if (folder / RESULTS).is_file():
            return failed_trials(folder)
        trials, keys = [], set()
        for path in recordings_in(folder):
            verdict = self._verdict(path)
            if verdict is None:
                continue
            key = verdict.get("key") or path.stem
            key = key if key not in keys else path.name
            keys.add(key)
            trials.append(verdict | {"key": key, "recording": path.name})
        return sorted(trials, key=lambda r: (bool(r.get("success")), r["key"]))

    def _verdict(self, path: Path) -> dict[str, Any] | None:
        """The verdict of a recording (None: unreadable), read once per version of the file."""
        stat = path.stat()
        stamp = (path, stat.st_mtime_ns, stat.st_size)
        if stamp not in self._verdicts:
            try:
                self._verdicts[stamp] = read_verdict(path)
            except ConfigError:
                self._verdicts[stamp] = None
        return self._verdicts[stamp]

    def trial_choices(self, run: str) -> dict[str, str]:
        """The trials of a run as the Trial list shows them: "key · verdict" -> key."""
        return {f"{t['key']} · {outcome_text(t)}": t["key"] for t in self.trials(run)}

    def load(self, run: str, key: str) -> Recording:
        """Open the recording of one trial; the time goes to its start."""
        trial = next((t for t in self.trials(run) if t["key"] == key), None)
        if trial is None:
            raise ConfigError(f"{run} has no recorded trial {key!r}")
        recording = Recording(self.root / run / trial["recording"])
        with self._lock:
            self.recording, self.trial = recording, trial
            self.t_s = recording.span_s[0]
        return recording

    def seek(self, t_s: float) -> Moment:
        """The scene at time `t_s` (clamped to the recording)."""
        with self._lock:
            if self.recording is None:
                raise ConfigError("load a recorded trial first")
            t0, t1 = self.recording.span_s
            self.t_s = min(max(t_s, t0), t1)
            return self.recording.at(self.t_s)

    def verdict_text(self) -> str:
        """One line on the loaded trial: outcome, failure mode and phase."""
        if self.trial is None:
            return "no trial loaded"
        t = self.trial
        return f"`{t['key']}`: {outcome_text(t)}, {t.get('handovers', '?')} handover(s)"
