"""Exceptions raised by the embedded simulator."""

from __future__ import annotations

from pathlib import Path


class SceneError(Exception):
    """A scene or episode source cannot be used; names the file and the problem."""

    def __init__(self, source: str | Path, problem: str) -> None:
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")


class RendererUnavailableError(RuntimeError):
    """No headless OpenGL (EGL) context could be created."""
