"""Where the repo's model files are, and a Drake parser that resolves them offline."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_NAME = "handover_models"  # models/package.xml


def models_dir() -> Path:
    """The models/ folder; HANDOVER_MODELS_DIR overrides it (e.g. for an installed copy)."""
    override = os.environ.get("HANDOVER_MODELS_DIR")
    path = Path(override) if override else Path(__file__).resolve().parents[1] / "models"
    if not (path / "package.xml").is_file():
        raise FileNotFoundError(
            f"no models/package.xml under {path}; set HANDOVER_MODELS_DIR to the repo's models folder"
        )
    return path


def make_parser(plant):
    """A pydrake Parser with `package://handover_models/...` mapped to models/ and no network."""
    from pydrake.multibody.parsing import Parser

    parser = Parser(plant)
    parser.package_map().Add(PACKAGE_NAME, str(models_dir()))
    return parser
