"""The knowledge-base switch: off, every M(target) comes from the LM; on (the
default), the KB's targets keep their rooms. Any target is answered, also one the agent's
category table lacks."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from room_reasoner.config import DEFAULT_ROOMS, Settings
from room_reasoner.domain.knowledge_base import load_default_kb
from room_reasoner.http import create_app
from room_reasoner.launch.cli import build_parser, settings_from_args

BODY = {"target": "refrigerator", "frontiers": [{"objects": ["oven", "sink"]}, {"objects": []}]}


def _client(tiny_backend, **settings) -> TestClient:
    app = create_app(
        Settings(backend="hf", **settings), backend=tiny_backend, load_in_background=False
    )
    return TestClient(app)


@pytest.mark.parametrize("target", ["refrigerator", "bed", "toilet paper"])
def test_knowledge_base_off_derives_every_target_with_the_lm(tiny_backend, target) -> None:
    body = {**BODY, "target": target}
    with _client(tiny_backend) as on, _client(tiny_backend, knowledge_base=False) as off:
        kb = on.post("/affinity", json=body).json()
        lm = off.post("/affinity", json=body).json()
        assert on.get("/info").json()["knowledge_base"] is True
        assert off.get("/info").json()["knowledge_base"] is False
    assert kb["target_rooms_source"] == "knowledge_base"
    assert kb["target_rooms"] == list(load_default_kb().rooms_for(target) or [])
    assert lm["target_rooms_source"] == "language_model"
    assert lm["target_rooms"] and set(lm["target_rooms"]) <= set(DEFAULT_ROOMS)
    assert len(lm["affinities"]) == 2


def test_a_target_outside_the_agents_table_is_still_answered(tiny_backend) -> None:
    # "hoverboard" is in neither the knowledge base nor nav_agent's category table: the
    # agent refuses it (hro-eval --targets), the service answers with the LM's rooms.
    assert load_default_kb().rooms_for("hoverboard") is None
    with _client(tiny_backend) as c:
        resp = c.post("/affinity", json={**BODY, "target": "hoverboard"})
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["target_rooms_source"] == "language_model" and out["target_rooms"]


def test_the_switch_from_env_and_cli(monkeypatch) -> None:
    assert Settings().knowledge_base is True
    assert Settings.from_env({"HRO_KNOWLEDGE_BASE": "off"}).knowledge_base is False
    assert Settings.from_env({"HRO_KNOWLEDGE_BASE": "on"}).knowledge_base is True
    monkeypatch.delenv("HRO_KNOWLEDGE_BASE", raising=False)
    off = build_parser().parse_args(["serve", "--no-knowledge-base"])
    assert settings_from_args(off).knowledge_base is False
    assert settings_from_args(build_parser().parse_args(["serve"])).knowledge_base is True
