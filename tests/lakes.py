"""Where the shared real lake maps are (``../shared/lakes`` beside the checkout)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAKES = ROOT.parent / "shared" / "lakes"
BUNDLED = ROOT / "shore" / "data" / "estany_de_lilla.geojson"
VERIFY = ROOT.parent / "shared" / "tools" / "verify_plan.py"


def lake(name: str) -> Path:
    path = LAKES / f"{name}.geojson"
    if not path.exists():
        pytest.skip(f"shared lake {name} not found at {LAKES}")
    return path
