from __future__ import annotations

import json

import pytest
from reasoner_paths import CATEGORIES

from room_reasoner.domain.knowledge_base import KnowledgeBase, load_default_kb
from room_reasoner.domain.labels import MAX_PROMPT_OBJECTS, canonical_objects, normalize_label


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        ("potted_plant", "potted plant"),
        ("  TV_Monitor ", "tv monitor"),
        ("Dining   Table", "dining table"),
        ("ArmChair", "arm chair"),
        ("TV", "tv"),
        ("sofa", "sofa"),
    ],
)
def test_normalize_label(raw: str, expected: str) -> None:
    assert normalize_label(raw) == expected


def test_canonical_order_and_duplicates() -> None:
    a = canonical_objects(["lamp", "Bed", "bed", "potted_plant"])
    b = canonical_objects(["potted plant", "bed", "lamp"])
    assert a.kept == b.kept == ("bed", "lamp", "potted plant")
    assert a.dropped == () and a.evidence
    assert not canonical_objects([]).evidence


def test_cap_keeps_the_clients_ranking() -> None:
    # 14 labels ranked by the client (most-mapped first), in reverse alphabetical order and
    # with the 14th repeated: the first 12 are kept, the 13th and 14th dropped in list order
    # (a frequency or alphabetical cap would keep "object a" and "object b").
    ranked = [f"object {chr(ord('n') - i)}" for i in range(14)]
    assert len(ranked) == MAX_PROMPT_OBJECTS + 2
    result = canonical_objects([*ranked, "Object_A", "object a"])
    assert result.kept == tuple(sorted(ranked[:MAX_PROMPT_OBJECTS]))  # the prompt sorts them
    assert result.dropped == ("object b", "object a")
    # a repeated label counts at its first position only
    assert canonical_objects(["sink", "bed", "sink", "lamp"], cap=2).dropped == ("lamp",)


def test_kb_covers_agent_categories_goals_and_aliases() -> None:
    kb = load_default_kb()
    table = json.loads(CATEGORIES.read_text())
    names = [n for n in table["names"] if n != "none"]
    for name in [*names, *table["goal"], *table["aliases"], "couch", "tv_monitor", "potted_plant"]:
        assert kb.rooms_for(name), f"knowledge base lacks {name!r}"
    assert len(kb.targets) >= 46  # six targets + at least 40 household objects
    assert kb.rooms_for("bed") == ("bedroom",)
    assert set(kb.rooms_for("tv")) == {"living room", "bedroom"}
    assert kb.rooms_for("couch") == kb.rooms_for("sofa")
    assert kb.rooms_for("beds") == ("bedroom",)  # plural
    assert kb.rooms_for("zebra") is None


def test_kb_file_errors_name_the_problem() -> None:
    with pytest.raises(ValueError, match="unknown 'sofa'"):
        KnowledgeBase.from_dict({"rooms": ["bedroom"], "targets": {}, "aliases": {"couch": "sofa"}})
    with pytest.raises(ValueError, match="bad rooms"):
        KnowledgeBase.from_dict(
            {"rooms": ["bedroom"], "targets": {"bed": ["attic"]}, "aliases": {}}
        )
    with pytest.raises(ValueError, match="needs"):
        KnowledgeBase.from_dict({"rooms": []})
