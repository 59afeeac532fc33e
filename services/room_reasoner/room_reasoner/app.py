"""Alias of `room_reasoner.http.create_app`, kept for code that imports the app from here
(the agent's integration tests). New code imports `room_reasoner.http`."""

from room_reasoner.http.app import create_app

__all__ = ["create_app"]
