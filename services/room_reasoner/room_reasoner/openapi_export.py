"""Entry point of `python -m room_reasoner.openapi_export OUTPUT.json` (`make openapi`); the
code is `room_reasoner.launch.openapi_export`."""

from room_reasoner.launch.openapi_export import main, openapi_spec, render

__all__ = ["main", "openapi_spec", "render"]

if __name__ == "__main__":
    raise SystemExit(main())
