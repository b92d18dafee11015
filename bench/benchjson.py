"""The JSON file every benchmark writes: its payload plus the machine it ran on."""
from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import Any, Dict


def machine() -> Dict[str, Any]:
    """CPU count, platform and Python version of this machine."""
    return {"cpus": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version()}


def write_json(path: os.PathLike | str, payload: Dict[str, Any]) -> None:
    """Write ``payload`` with ``machine`` added to ``path`` (parents created) and say so."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**payload, "machine": machine()}, indent=1, default=str) + "\n")
    print(f"wrote {path}")
