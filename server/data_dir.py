"""Where HOUSTON keeps a user's data when no folder is named: `$XDG_DATA_HOME/houston`, or
`~/.local/share/houston` (the XDG base-directory default), never the current directory."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["default_demos_dir", "user_data_dir"]


def user_data_dir() -> Path:
    """The per-user data folder (not created here)."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "houston"


def default_demos_dir() -> Path:
    """Where the console's labelled demonstrations go unless `--demos` names a folder."""
    return user_data_dir() / "demos"
