"""The FastAPI app over the reasoner service (`create_app`)."""

from room_reasoner.http.app import create_app

__all__ = ["create_app"]
