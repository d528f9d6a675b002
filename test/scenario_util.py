"""Test helper: short variants of the shipped scenarios, written to a temp dir."""
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "config" / "scenarios" / "paper.yaml"


def short_scenario(tmp_path: Path, duration: float, name: str = "short.yaml", **changes) -> Path:
    """paper.yaml with ``duration`` (s) and top-level ``changes``; vehicle path made absolute."""
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"] = str((PAPER.parent / data["vehicle"]).resolve())
    data["duration"] = float(duration)
    data.update(changes)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
