"""Reviewing recorded trials in the console: pick an evaluation run and a trial (failures
first), load its recording, move through it in time."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from houston.core.errors import ConfigError
from houston.server.runs.evaluate import RESULTS
from houston.server.runs.recording_reader import Moment, Recording, failed_trials


class ReviewSession:
    """The review state: runs under `root`, the loaded recording and the time shown."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.recording: Recording | None = None
        self.trial: dict[str, Any] | None = None
        self.t_s = 0.0
        self._lock = threading.Lock()

    def runs(self) -> list[str]:
        """Evaluation run directories under the root (relative names), newest first."""
        if not self.root.is_dir():
            return []
        found = [p.parent for p in self.root.rglob(RESULTS)]
        found.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        return [str(p.relative_to(self.root)) for p in found]

    def trials(self, run: str) -> list[dict[str, Any]]:
        """Recorded trials of a run, failures first."""
        return failed_trials(self.root / run)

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
        outcome = "success" if t["success"] else f"failure {t['failure_mode']} in {t['failure_phase']}"
        return f"`{t['key']}`: {outcome}, {t['handovers']} handover(s)"
