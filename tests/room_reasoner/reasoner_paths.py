"""Paths shared by the tests."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CATEGORIES = REPO / "services" / "nav_agent" / "nav_agent" / "data" / "categories.json"
OPENAPI = REPO / "openapi" / "openapi.json"
RECORDS = REPO / "docs" / "results"  # the dated result records
