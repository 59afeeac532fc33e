"""Entry point of the documented commands `python -m room_reasoner.ray_serve ...` and
`serve run room_reasoner.ray_serve:build_app ...`; the launcher is
`room_reasoner.launch.ray_serve`."""

from room_reasoner.launch.ray_serve import ReasonerDeployment, build_app, main, reasoner_app

__all__ = ["ReasonerDeployment", "build_app", "main", "reasoner_app"]

if __name__ == "__main__":
    raise SystemExit(main())
