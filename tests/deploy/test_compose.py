"""docker-compose.yml follows the Compose Specification and matches the repository.

Each mutation test breaks a copy of the real file in one way a person could and expects the
matching check to catch it, so that none of the checks can pass vacuously.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import deploy_checks as dc
import pytest

Doc = dict[str, Any]


@pytest.fixture(scope="module")
def doc() -> Doc:
    return dc.load_compose()


def test_compose_file_follows_the_compose_specification(doc: Doc) -> None:
    assert dc.schema_problems(doc) == []


def test_compose_file_matches_the_repository(doc: Doc) -> None:
    assert dc.compose_problems(doc) == []


def test_environment_overrides_keep_it_valid() -> None:
    # The README's ways of pointing the reasoner at another LM.
    env = {"HRO_BACKEND": "hf", "HRO_MODEL": "gpt2", "HRO_VLLM_MODEL": "facebook/opt-125m"}
    doc = dc.load_compose(env=env)
    assert dc.schema_problems(doc) == []
    assert dc.compose_problems(doc) == []
    assert "HRO_BACKEND=hf" in doc["services"]["reasoner"]["environment"]
    assert "--served-model-name" in doc["services"]["vllm"]["command"]


def test_interpolation() -> None:
    env = {"A": "1", "EMPTY": ""}
    assert dc.interpolate("${A}-${B:-2}-${EMPTY:-3}-${EMPTY-4}-$A-$$A-${B}", env) == "1-2-3--1-$A-"


def test_required_services_and_profile(doc: Doc) -> None:
    services = doc["services"]
    assert {"reasoner", "agent"} <= set(services)
    assert not services["reasoner"].get("profiles") and not services["agent"].get("profiles")
    vllm = [n for n, s in services.items() if "vllm" in (s.get("profiles") or [])]
    assert any(services[n].get("image", "").startswith("vllm/vllm-openai:") for n in vllm)
    backends = [
        e
        for n in vllm
        for e in dc._environment(services[n]).items()
        if e == ("HRO_BACKEND", "openai")
    ]
    assert backends, "a reasoner of the vllm profile uses the openai backend"


def test_cpu_engine_profile(doc: Doc) -> None:
    """Profile vllm-cpu: vLLM's CPU build from this repository serves the packaged copy with
    the flags of `make check-vllm`, and an openai reasoner scores through it."""
    services = doc["services"]
    cpu = {n for n, s in services.items() if "vllm-cpu" in (s.get("profiles") or [])}
    engines = [
        n
        for n in cpu
        if services[n].get("build", {}).get("dockerfile", "").endswith("vllm_cpu/Dockerfile")
    ]
    assert engines == ["vllm-cpu"]
    command = services["vllm-cpu"]["command"]
    for flag, value in dc.flag_pairs(dc.check_vllm().VLLM_SERVE_FLAGS):
        assert flag in command and (value is None or command[command.index(flag) + 1] == value)
    env = dc._environment(services["reasoner-vllm-cpu"])
    assert env["HRO_BACKEND"] == "openai"
    assert env["HRO_OPENAI_BASE_URL"] == "http://vllm-cpu:8001"
    assert "http://reasoner-vllm-cpu:8000" in services["agent-vllm-cpu"]["command"]
    assert cpu == {"reasoner-packaged", "vllm-cpu", "reasoner-vllm-cpu", "agent-vllm-cpu"}


def _svc(name: str) -> Callable[[Doc], dict]:
    return lambda d: d["services"][name]


def _set(path: list[Any], value: Any) -> Callable[[Doc], None]:
    def mutate(d: Doc) -> None:
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _replace_in_command(service: str, old: str, new: str) -> Callable[[Doc], None]:
    def mutate(d: Doc) -> None:
        cmd = d["services"][service]["command"]
        cmd[cmd.index(old)] = new

    return mutate


def _drop_from_command(service: str, flag: str) -> Callable[[Doc], None]:
    def mutate(d: Doc) -> None:
        cmd = d["services"][service]["command"]
        i = cmd.index(flag)
        del cmd[i : i + 2]

    return mutate


def _env(service: str, old: str, new: str | None) -> Callable[[Doc], None]:
    def mutate(d: Doc) -> None:
        env = d["services"][service]["environment"]
        i = env.index(old)
        if new is None:
            del env[i]
        else:
            env[i] = new

    return mutate


def _no_packaged_reasoner(d: Doc) -> None:
    """No service converts the packaged model: reasoner-packaged on hf, reasoner on auto."""
    _replace_in_command("reasoner-packaged", "packaged", "hf")(d)
    d["services"]["reasoner"]["environment"].remove("HRO_BACKEND=packaged")


SCHEMA_MUTATIONS = [
    ("misspelt key", _set(["services", "reasoner", "helthcheck"], {})),
    ("port as a mapping", _set(["services", "reasoner", "ports"], {"8000": 8000})),
    (
        "depends_on condition",
        _set(["services", "agent", "depends_on", "reasoner"], {"condition": "up"}),
    ),
    ("healthcheck retries", _set(["services", "reasoner", "healthcheck", "retries"], "three")),
    ("unknown top-level key", _set(["service"], {})),
]


@pytest.mark.parametrize("what,mutate", SCHEMA_MUTATIONS, ids=[m[0] for m in SCHEMA_MUTATIONS])
def test_schema_catches(doc: Doc, what: str, mutate: Callable[[Doc], None]) -> None:
    broken = copy.deepcopy(doc)
    mutate(broken)
    assert dc.schema_problems(broken), what


REFERENCE_MUTATIONS = [
    (
        "missing Dockerfile",
        _set(["services", "reasoner", "build", "dockerfile"], "services/room_reasoner/Dockerfil"),
        "does not exist",
    ),
    (
        "missing context",
        _set(["services", "agent", "build", "context"], "services/agent"),
        "not a folder",
    ),
    (
        "unknown script",
        _replace_in_command("reasoner", "hro-reasoner", "hro-reasonr"),
        "no console script",
    ),
    ("unknown flag", _replace_in_command("reasoner", "--host", "--hots"), "rejects its arguments"),
    (
        "bad backend flag",
        lambda d: d["services"]["reasoner"]["command"].extend(["--backend", "gpt"]),
        "rejects its arguments",
    ),
    ("loopback bind", _drop_from_command("reasoner", "--host"), "unreachable"),
    (
        "published port",
        _set(["services", "reasoner", "ports"], ["127.0.0.1:8000:8080"]),
        "publishes port 8080",
    ),
    (
        "listening port",
        _replace_in_command("reasoner", "8000", "8080"),
        "health check port 8000 != 8080",
    ),
    (
        "health check port",
        _set(
            ["services", "reasoner", "healthcheck", "test"],
            [
                "CMD",
                "python",
                "-c",
                "import urllib.request as u; u.urlopen('http://127.0.0.1:8001/readyz')",
            ],
        ),
        "health check port",
    ),
    (
        "health check path",
        _set(
            ["services", "reasoner", "healthcheck", "test"],
            [
                "CMD",
                "python",
                "-c",
                "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/ready')",
            ],
        ),
        "no app route",
    ),
    (
        "curl health check",
        _set(
            ["services", "reasoner", "healthcheck", "test"],
            ["CMD", "curl", "-f", "http://127.0.0.1:8000/readyz"],
        ),
        "not in the image",
    ),
    (
        "healthy without healthcheck",
        lambda d: d["services"]["reasoner"].pop("healthcheck"),
        "has no healthcheck",
    ),
    (
        "agent reasoner host",
        _replace_in_command("agent", "http://reasoner:8000", "http://reasonr:8000"),
        "names no service",
    ),
    (
        "agent reasoner port",
        _replace_in_command("agent", "http://reasoner:8000", "http://reasoner:8001"),
        "reasoner port 8001",
    ),
    ("agent not waiting", _set(["services", "agent", "depends_on"], ["reasoner"]), "must wait"),
    (
        "results not mounted",
        _replace_in_command("agent", "/runs/compose-packaged", "/results"),
        "not in a mounted folder",
    ),
    (
        "houses not in image",
        _replace_in_command("agent", "services/nav_agent/nav_agent/data/houses", "houses"),
        "not in the image",
    ),
    (
        "agent image lacks reasoner",
        _set(["services", "agent", "command"], ["hro-reasoner", "serve", "--host", "0.0.0.0"]),
        "does not install",
    ),
    ("undeclared volume", lambda d: d["volumes"].pop("model-cache"), "not declared"),
    (
        "cache not in a volume",
        _set(["services", "reasoner", "volumes"], ["./cache:/home/hro/.cache"]),
        "not in a named volume",
    ),
    (
        "absolute bind mount",
        _set(["services", "agent", "volumes"], ["/tmp/runs:/runs"]),
        "outside the project",
    ),
    ("unknown setting", _env("reasoner", "HRO_MODEL", "HRO_MODLE"), "no reasoner setting"),
    ("bad backend", _env("reasoner", "HRO_BACKEND=packaged", "HRO_BACKEND=gpt"), "not in"),
    (
        "openai engine URL",
        _env(
            "reasoner-vllm",
            "HRO_OPENAI_BASE_URL=http://vllm:8001",
            "HRO_OPENAI_BASE_URL=http://llm:8001",
        ),
        "names no compose service",
    ),
    (
        "openai engine port",
        _env(
            "reasoner-vllm",
            "HRO_OPENAI_BASE_URL=http://vllm:8001",
            "HRO_OPENAI_BASE_URL=http://vllm:8000",
        ),
        "listens on 8001",
    ),
    ("served model name", _env("reasoner-vllm", "HRO_MODEL=gpt2", "HRO_MODEL=gpt3"), "serves"),
    (
        "floating vllm tag",
        _set(["services", "vllm", "image"], "vllm/vllm-openai:latest"),
        "not pinned",
    ),
    ("untagged vllm", _set(["services", "vllm", "image"], "vllm/vllm-openai"), "not pinned"),
    (
        "cpu engine dtype",
        _replace_in_command("vllm-cpu", "float32", "bfloat16"),
        "make check-vllm checks --dtype float32",
    ),
    (
        "cpu engine not eager",
        lambda d: d["services"]["vllm-cpu"]["command"].remove("--enforce-eager"),
        "lacks --enforce-eager",
    ),
    (
        "cpu engine model path",
        _replace_in_command(
            "vllm-cpu", "/models/hro/models/SmolLM2-135M-Instruct", "/models/SmolLM2-135M-Instruct"
        ),
        "is not the packaged copy",
    ),
    (
        "cpu engine volume",
        _set(["services", "vllm-cpu", "volumes"], ["hf-cache:/models:ro"]),
        "is not the packaged copy",
    ),
    (
        "cpu engine not waiting for the copy",
        lambda d: d["services"]["vllm-cpu"].pop("depends_on"),
        "must wait for reasoner or reasoner-packaged",
    ),
    ("copy maker not packaged", _no_packaged_reasoner, "is not the packaged copy"),
    (
        "unknown engine module",
        _set(
            ["services", "vllm-cpu", "entrypoint"],
            ["python", "-m", "vllm.entrypoints.api_servr"],
        ),
        "no known engine module",
    ),
    (
        "cpu engine health port",
        _set(
            ["services", "vllm-cpu", "healthcheck", "test"],
            [
                "CMD",
                "python",
                "-c",
                "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/health')",
            ],
        ),
        "health check port 8000 != 8001",
    ),
    (
        "cpu engine URL port",
        _env(
            "reasoner-vllm-cpu",
            "HRO_OPENAI_BASE_URL=http://vllm-cpu:8001",
            "HRO_OPENAI_BASE_URL=http://vllm-cpu:8000",
        ),
        "listens on 8001",
    ),
    (
        "flag overrides the environment",
        lambda d: d["services"]["reasoner-vllm-cpu"]["command"].extend(["--backend", "packaged"]),
        "not in a named volume",  # the flag wins over HRO_BACKEND=openai, as in cli.py
    ),
    (
        "profile leak",
        lambda d: d["services"]["agent"]["depends_on"].update(
            {"vllm": {"condition": "service_healthy"}}
        ),
        "not in its profiles",
    ),
    (
        "undefined dependency",
        lambda d: d["services"]["agent"]["depends_on"].update(
            {"db": {"condition": "service_started"}}
        ),
        "undefined service",
    ),
]


@pytest.mark.parametrize(
    "what,mutate,expected", REFERENCE_MUTATIONS, ids=[m[0] for m in REFERENCE_MUTATIONS]
)
def test_reference_checks_catch(
    doc: Doc, what: str, mutate: Callable[[Doc], None], expected: str
) -> None:
    assert not any(expected in p for p in dc.compose_problems(doc))  # new with the mutation
    broken = copy.deepcopy(doc)
    mutate(broken)
    problems = dc.compose_problems(broken)
    assert any(expected in p for p in problems), (what, problems)
