import json

import pytest

from nav_agent.eval.records import EpisodeRecord, classify_failure
from nav_agent.eval.results_file import ResultsWriter, read_records
from nav_agent.eval.summary import summarise, write_summary


def make(ep: str, target: str, success: bool, spl: float, dts: float, **kw) -> EpisodeRecord:
    return EpisodeRecord(
        scene=kw.pop("scene", "house_0"),
        episode_id=ep,
        target=target,
        success=success,
        spl=spl,
        dts=dts,
        steps=kw.pop("steps", 100),
        path_length=kw.pop("path_length", 10.0),
        start_geodesic=kw.pop("start_geodesic", 5.0),
        reasoner_calls=kw.pop("reasoner_calls", 3),
        degraded=kw.pop("degraded", False),
        failure=kw.pop("failure", "success" if success else "timeout"),
        **kw,
    )


def test_sr_spl_dts_arithmetic():
    recs = [
        make("0", "bed", True, 0.5, 0.0),
        make("1", "bed", False, 0.0, 2.0),
        make("2", "chair", True, 1.0, 0.0),
        make("3", "chair", True, 0.25, 0.0),
    ]
    s = summarise(recs, policy="hro", model="m", backend="b")
    assert s["episodes"] == 4
    assert s["sr"] == pytest.approx(0.75)
    assert s["spl"] == pytest.approx((0.5 + 0 + 1 + 0.25) / 4)
    assert s["dts"] == pytest.approx(0.5)
    assert s["per_category"]["bed"] == {"n": 2, "sr": 0.5, "spl": 0.25}
    assert s["per_category"]["chair"]["sr"] == 1.0
    assert s["per_category"]["chair"]["spl"] == pytest.approx(0.625)
    assert s["failures"]["timeout"] == 1


def test_empty_run_summary_is_zero():
    s = summarise([], policy="random", model="m", backend="b")
    assert s["episodes"] == 0 and s["sr"] == 0.0 and s["per_category"] == {}


def test_record_rejects_inconsistent_fields():
    with pytest.raises(ValueError, match="failure"):
        make("0", "bed", True, 0.5, 0.0, failure="timeout")
    with pytest.raises(ValueError, match="spl"):
        make("0", "bed", True, 1.5, 0.0)
    with pytest.raises(ValueError, match="lacks"):
        EpisodeRecord.from_json({"scene": "x"})


def test_classify_failure_precedence():
    assert classify_failure(success=True, called_stop=True, stuck=True) == "success"
    assert classify_failure(success=False, called_stop=True, stuck=True) == "wrong_stop"
    assert classify_failure(success=False, called_stop=False, stuck=True) == "collision_stuck"
    assert classify_failure(success=False, called_stop=False, stuck=False) == "timeout"


def test_results_file_survives_a_torn_last_line(tmp_path):
    path = tmp_path / "episodes.jsonl"
    with ResultsWriter(path) as w:
        w.append(make("0", "bed", True, 0.5, 0.0))
        w.append(make("1", "tv", False, 0.0, 3.0))
    with path.open("ab") as fh:  # what SIGKILL mid-write leaves
        fh.write(b'{"scene": "house_0", "episode_id": "2", "tar')
    assert [r.episode_id for r in read_records(path)] == ["0", "1"]
    with ResultsWriter(path) as w:  # resume appends after repairing the tail
        w.append(make("2", "tv", True, 1.0, 0.0))
    assert [r.episode_id for r in read_records(path)] == ["0", "1", "2"]
    for line in path.read_text().splitlines():
        json.loads(line)


def test_results_file_rejects_corruption_in_the_middle(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"bad": 1}\n' + json.dumps(make("0", "bed", True, 0.5, 0.0).to_json()) + "\n")
    with pytest.raises(ValueError, match=r"episodes\.jsonl:1"):
        read_records(path)


def test_summary_files_and_schema(tmp_path):
    recs = [make("0", "bed", True, 0.5, 0.0), make("1", "tv", False, 0.0, 1.0)]
    summary = summarise(recs, policy="hro", model="SmolLM2", backend="packaged")
    write_summary(tmp_path, summary)
    loaded = json.loads((tmp_path / "summary.json").read_text())
    for key in ("episodes", "sr", "spl", "dts", "per_category", "policy", "model", "backend"):
        assert key in loaded
    assert 0.0 <= loaded["sr"] <= 1.0 and 0.0 <= loaded["spl"] <= 1.0
    assert "| bed | 1 | 100.0 | 50.0 |" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "per_category.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
