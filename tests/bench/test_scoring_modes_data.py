"""bench/eval_scoring_modes.dev_data_paths: the three inputs of the scoring-modes and int8
tables, or a message naming the folder when one is missing."""

from __future__ import annotations

from pathlib import Path

import eval_scoring_modes as esm
import pytest


def _make(root: Path, skip: str | None = None) -> None:
    for rel, folder in (
        ("rooms/dev_rooms.json", False),
        ("houses/procthor-dev", True),
        ("procthor/asset-database.json", False),
    ):
        if rel == skip:
            continue
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir() if folder else path.write_text("{}")


def test_all_three_present_gives_their_paths(tmp_path: Path) -> None:
    _make(tmp_path)
    dev, houses, assets = esm.dev_data_paths(tmp_path) or (None, None, None)
    assert dev == tmp_path / "rooms" / "dev_rooms.json"
    assert houses == tmp_path / "houses" / "procthor-dev"
    assert assets == tmp_path / "procthor" / "asset-database.json"


@pytest.mark.parametrize(
    "missing", ["rooms/dev_rooms.json", "houses/procthor-dev", "procthor/asset-database.json"]
)
def test_any_missing_input_is_said_with_the_folder(tmp_path: Path, missing: str, capsys) -> None:
    _make(tmp_path, skip=missing)
    assert esm.dev_data_paths(tmp_path) is None
    err = capsys.readouterr().err
    assert str(tmp_path.resolve()) in err and "HRO_SHARED_DATA" in err
