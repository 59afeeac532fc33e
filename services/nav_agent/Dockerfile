# syntax=docker/dockerfile:1
# HRO navigation agent and evaluation harness image (CPU, headless EGL rendering).
# Build from the repository root, which holds the shared pins in requirements/:
#   docker build -f services/nav_agent/Dockerfile -t hro/nav-agent:0.1.0 .
# (docker-compose.yml does exactly this.)
FROM python:3.11.13-slim-bookworm

# EGL + Mesa (llvmpipe software rasteriser) for the simulator's headless moderngl context.
# Debian bookworm's stable archive fixes the versions of these libraries.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri \
    && rm -rf /var/lib/apt/lists/*

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1 \
    HOME=/home/hro \
    MPLCONFIGDIR=/tmp/matplotlib

# Unprivileged user; uid 1000 matches the usual first host user, so the ./runs bind mount
# stays writable (docker-compose.yml lets HRO_UID/HRO_GID override it).
RUN useradd --create-home --uid 1000 --user-group hro

WORKDIR /opt/hro
COPY requirements/constraints.txt requirements/
COPY services/nav_agent/ services/nav_agent/
RUN pip install -c requirements/constraints.txt ./services/nav_agent

USER hro
CMD ["hro-eval", "--help"]
