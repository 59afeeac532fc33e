"""Write the app's OpenAPI spec: `python -m room_reasoner.openapi_export openapi/openapi.json`."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from room_reasoner.config import Settings
from room_reasoner.http.app import create_app


def openapi_spec() -> dict[str, Any]:
    """The spec of an app that loads nothing (the spec does not depend on the backend)."""
    return create_app(Settings()).openapi()


def render() -> str:
    return json.dumps(openapi_spec(), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m room_reasoner.openapi_export OUTPUT.json", file=sys.stderr)
        return 2
    out = Path(args[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
