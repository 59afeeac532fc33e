import pytest

from nav_agent.categories import load_categories, normalise_label


def test_goal_categories_in_benchmark_order():
    table = load_categories()
    assert table.goal_names == ["chair", "sofa", "potted plant", "bed", "toilet", "tv"]
    assert table.names[0] == "none"
    assert table.num_categories >= 36


def test_aliases_and_procthor_types():
    table = load_categories()
    assert table.id_of("couch") == table.id_of("sofa")
    assert table.id_of("tv_monitor") == table.id_of("tv")
    assert table.id_of("potted_plant") == table.id_of("potted plant")
    assert table.id_of("ArmChair") == table.id_of("chair")
    assert table.procthor_id("Pen") == 0
    assert table.goal_id(table.goal_index("Television")) == table.id_of("tv")


def test_gibson_channels_are_known():
    table = load_categories()
    assert len(table.gibson_channels) == 15
    for name in table.gibson_channels:
        table.id_of(name)


def test_unknown_label_names_the_label():
    with pytest.raises(KeyError, match="spaceship"):
        load_categories().id_of("spaceship")


def test_normalise_label():
    assert normalise_label("  Potted_Plant ") == "potted plant"
    assert normalise_label("DiningTable") == "dining table"
