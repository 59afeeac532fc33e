"""Launchers: `hro-reasoner` (cli), Ray Serve (ray_serve) and the OpenAPI export."""
