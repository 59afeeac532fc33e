"""Command line: `hro-reasoner serve [--host 127.0.0.1] [--port 8000] [--backend ...]`."""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from room_reasoner.config import BACKENDS, SCORING_MODES, Settings, SettingsError
from room_reasoner.errors import BackendConfigError, BackendUnavailable

# Defaults of `serve`: loopback only unless the user asks for another interface.
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000
# The worked example that ends `--help` (the docs tests parse its command line).
EXAMPLE = """example: serve the packaged offline LM here, then ask it about two frontiers:
  hro-reasoner serve --backend packaged --port 8000
  curl -s http://127.0.0.1:8000/room-distribution -H 'Content-Type: application/json' \\
    -d '{"frontiers": [{"objects": ["bed", "lamp"]}, {"objects": []}]}'
  (the interactive API page is http://127.0.0.1:8000/docs)"""
# Bind addresses only this machine can reach (no warning about a missing API key).
LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})

log = logging.getLogger("room_reasoner")


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog="hro-reasoner", description="HRO room reasoner", epilog=EXAMPLE, formatter_class=raw
    )
    sub = parser.add_subparsers(dest="command")
    serve = sub.add_parser(
        "serve", help="run the HTTP service", epilog=EXAMPLE, formatter_class=raw
    )
    serve.add_argument("--host", default=DEFAULT_HOST, help=f"bind address ({DEFAULT_HOST})")
    serve.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port ({DEFAULT_PORT})")
    serve.add_argument(
        "--backend",
        choices=BACKENDS,
        help="embedding (default: all-mpnet-base-v2), auto (GPT-2 if cached, else packaged), hf, "
        "packaged (SmolLM2-135M), openai (vLLM)",
    )
    serve.add_argument(
        "--model",
        help="hf: model id or folder (default gpt2); openai: served model name; embedding: "
        "all-mpnet-base-v2 (default), all-MiniLM-L6-v2 or a local folder",
    )
    serve.add_argument("--scoring", choices=SCORING_MODES, help="scoring mode")
    serve.add_argument("--openai-base-url", help="openai backend: engine URL (vLLM)")
    serve.add_argument("--device", help="torch device for hf/packaged (default cpu)")
    serve.add_argument(
        "--api-key",
        help="require this key (X-API-Key or Authorization: Bearer) on every endpoint but "
        "/healthz and /readyz; prefer the HRO_API_KEY variable (argv is visible to `ps`)",
    )
    serve.add_argument(
        "--rate-limit",
        type=float,
        help="requests per second per client IP (default 50; 0 = off; HRO_RATE_LIMIT_RPS)",
    )
    serve.add_argument(
        "--no-knowledge-base",
        action="store_true",
        help="M(target) from the LM for every target, the knowledge base unused "
        "(HRO_KNOWLEDGE_BASE=off)",
    )
    serve.add_argument(
        "--no-label-weights",
        action="store_true",
        help="embedding backend: zero-shot room scores, without the label weights fitted on "
        "real homes (HRO_LABEL_WEIGHTS=off)",
    )
    serve.add_argument("--log-level", default="info", choices=["debug", "info", "warning"])
    return parser


def settings_from_args(args: argparse.Namespace) -> Settings:
    """The HRO_* environment with the flags given on the command line."""
    return Settings.from_env().with_overrides(
        backend=args.backend,
        model=args.model,
        scoring=args.scoring,
        openai_base_url=args.openai_base_url,
        device=args.device,
        api_key=args.api_key,
        rate_limit_rps=args.rate_limit,
        knowledge_base=False if args.no_knowledge_base else None,
        label_weights=False if args.no_label_weights else None,
    )


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["serve", *(argv if argv is not None else sys.argv[1:])])
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    try:
        settings = settings_from_args(args)
    except SettingsError as exc:
        print(f"hro-reasoner: {exc}", file=sys.stderr)
        return 2

    from room_reasoner.http.app import create_app
    from room_reasoner.runtime.service import ReasonerService

    # Load before serving so a bad configuration fails here with a clear message; a remote
    # engine that is merely down is retried in the background (503 until it answers).
    service = ReasonerService(settings)
    try:
        service.start(background=False)
    except BackendUnavailable as exc:
        log.warning("%s; serving anyway, /readyz is 503 until it answers", exc.message)
        service = ReasonerService(settings)
        service.start(background=True)
    except (BackendConfigError, SettingsError, OSError, ValueError) as exc:
        print(
            f"hro-reasoner: cannot start backend {settings.backend_name!r}: {exc}", file=sys.stderr
        )
        return 2
    if args.host not in LOOPBACK_HOSTS and not settings.api_key:
        log.warning(
            "serving on %s without an API key: anyone who can reach it may use it "
            "(set HRO_API_KEY)",
            args.host,
        )
    info = service.info()
    log.info(
        "serving model %s via backend %s (scoring %s) on http://%s:%d",
        info["model"],
        info["backend"],
        info["scoring"],
        args.host,
        args.port,
    )
    app = create_app(settings, service=service)
    _serve(app, args.host, args.port, args.log_level)
    return 0


def _serve(app: Any, host: str, port: int, log_level: str) -> None:
    """Run uvicorn and log the URL of the interactive API page once the server listens."""
    import uvicorn

    url = f"http://{host}:{port}"

    class AnnouncingServer(uvicorn.Server):
        async def startup(self, sockets: list[Any] | None = None) -> None:
            await super().startup(sockets=sockets)
            if self.started:
                log.info("ready on %s; API docs: %s/docs", url, url)

    AnnouncingServer(uvicorn.Config(app, host=host, port=port, log_level=log_level)).run()
