"""What the README claims of the shared ProcTHOR houses: every house loads with 0 skipped
objects (no object left out of the scene as an unknown asset).

One case per collection under ../shared/data/houses, each checked house by house; skipped
with a clear message when the shared data is absent (HRO_SHARED_DATA points elsewhere).
"""

from __future__ import annotations

import pytest
from sim_builders import shared_path

from nav_agent.sim import load_houses

# procthor-large (58 houses, a ProcTHOR-100K variant with Objaverse objects): 2,963 of its
# 9,675 objects have an `Obja*` objectType (ObjaPicture, ObjaBathtub, ObjaCommode, ...) that
# is neither in the asset database nor a known ProcTHOR type, so the loader skips them in
# every one of its houses (measured 2026-12-17). Strict: the mark fails once they load.
LARGE_SKIPS = (
    "procthor-large: Objaverse objects (objectType 'Obja*', assetId not in the asset "
    "database) are skipped as unknown assets in all 58 houses"
)
COLLECTIONS = [
    ("procthor-apache", 37),
    ("procthor-dev", 60),
    pytest.param("procthor-large", 58, marks=pytest.mark.xfail(strict=True, reason=LARGE_SKIPS)),
]


@pytest.mark.parametrize(("collection", "houses"), COLLECTIONS)
def test_every_shared_house_loads_without_skipped_objects(collection: str, houses: int) -> None:
    scenes = load_houses(shared_path("houses", collection))  # skips when the data is absent
    assert len(scenes) >= houses  # the README's count: none silently missing
    skipped = {s.name: s.report.skipped for s in scenes if s.report.skipped}
    total = sum(len(v) for v in skipped.values())
    assert skipped == {}, f"{collection}: {total} objects skipped in {len(skipped)} houses"
    for scene in scenes:
        assert scene.report.objects > 0 and scene.report.kept == scene.report.objects
