"""Settings: HRO_* variables and the text parser shared with the Ray Serve launcher."""

from __future__ import annotations

from pathlib import Path

import pytest

from room_reasoner.config import Settings, SettingsError, parse_setting


def test_settings_from_env() -> None:
    s = Settings.from_env({"HRO_BACKEND": "hf", "HRO_CACHE_SIZE": "7", "HRO_SCORING": "room_mean"})
    assert (s.backend, s.cache_size, s.scoring) == ("hf", 7, "room_mean")
    with pytest.raises(SettingsError, match="HRO_CACHE_SIZE"):
        Settings.from_env({"HRO_CACHE_SIZE": "many"})
    with pytest.raises(SettingsError, match="scoring must be one of"):
        Settings(scoring="best")  # type: ignore[arg-type]


def test_parse_setting_by_field_type() -> None:
    assert parse_setting("cache_size", "12") == 12
    assert parse_setting("batch_window_ms", "0.5") == 0.5
    assert parse_setting("allow_download", " Yes ") is True
    assert parse_setting("allow_download", "0") is False
    assert parse_setting("cache_dir", "~/x") == Path.home() / "x"
    assert parse_setting("model", "gpt2") == "gpt2"
    with pytest.raises(ValueError):
        parse_setting("max_queue", "lots")
    s = Settings.from_env({"HRO_ALLOW_DOWNLOAD": "off", "HRO_BATCH_WINDOW_MS": "3"})
    assert s.allow_download is False and s.batch_window_ms == 3.0
