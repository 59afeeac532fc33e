from __future__ import annotations

import json
import subprocess
import sys

import pytest
from reasoner_paths import OPENAPI, REPO

from room_reasoner.launch.cli import build_parser, main
from room_reasoner.launch.openapi_export import openapi_spec, render


def test_openapi_file_matches_the_app() -> None:
    assert OPENAPI.is_file(), "openapi/openapi.json missing: run `make openapi`"
    assert json.loads(OPENAPI.read_text()) == openapi_spec(), (
        "openapi/openapi.json is stale: run `make openapi`"
    )
    assert OPENAPI.read_text() == render()


def test_openapi_has_the_endpoints_and_error_envelope() -> None:
    spec = openapi_spec()
    paths = ["/v1/room-distribution", "/v1/affinity", "/v1/room-adjacency", "/v1/info"]
    paths += ["/healthz", "/readyz", "/metrics"]
    assert sorted(spec["paths"]) == sorted(paths)
    responses = spec["paths"]["/v1/affinity"]["post"]["responses"]
    for code in ("401", "413", "415", "422", "429", "503"):
        assert responses[code]["content"]["application/json"]["schema"]["$ref"].endswith(
            "ErrorResponse"
        )


def test_export_writes_file(tmp_path) -> None:
    out = tmp_path / "spec.json"
    subprocess.run(
        [sys.executable, "-m", "room_reasoner.openapi_export", str(out)], check=True, cwd=REPO
    )
    assert json.loads(out.read_text()) == openapi_spec()


def test_cli_defaults_bind_loopback() -> None:
    args = build_parser().parse_args(["serve"])
    assert (args.host, args.port) == ("127.0.0.1", 8000)
    args = build_parser().parse_args(
        ["serve", "--backend", "hf", "--model", "gpt2", "--scoring", "room_loglik"]
    )
    assert (args.backend, args.model, args.scoring) == ("hf", "gpt2", "room_loglik")


def test_cli_rejects_bad_values(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["serve", "--scoring", "nonsense"])
    assert "invalid choice" in capsys.readouterr().err


def test_cli_openai_without_model_fails_cleanly(capsys, monkeypatch) -> None:
    monkeypatch.delenv("HRO_MODEL", raising=False)
    assert main(["serve", "--backend", "openai"]) == 2
    assert "needs --model" in capsys.readouterr().err


def test_module_entry_point_help() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "room_reasoner", "serve", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "--backend" in out.stdout and "--scoring" in out.stdout


def test_cli_prefix_only_scoring_on_openai_fails_cleanly(capsys) -> None:
    args = build_parser().parse_args(["serve", "--scoring", "object_nb_prefix"])
    assert args.scoring == "object_nb_prefix"
    assert (
        main(["serve", "--backend", "openai", "--model", "m", "--scoring", "object_nb_prefix"]) == 2
    )
    assert "needs a local torch backend" in capsys.readouterr().err
