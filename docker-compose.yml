# HRO on docker-compose (Compose Specification; needs Docker Compose v2).
#
#   mkdir -p runs && docker compose up agent
#       reasoner (packaged SmolLM2-135M, CPU) + agent running hro-eval on the shipped houses;
#       results land in ./runs/compose-packaged (rerunning resumes).
#   HRO_BACKEND=hf HRO_MODEL=gpt2 docker compose up agent
#       same with GPT-2 (or any Hugging Face causal LM id) loaded by the reasoner.
#   mkdir -p runs && docker compose --profile vllm up agent-vllm
#       vLLM (GPU) serves the LM, reasoner-vllm scores through its OpenAI-compatible API,
#       agent-vllm writes ./runs/compose-vllm.
#   mkdir -p runs && docker compose --profile vllm-cpu up agent-vllm-cpu
#       vLLM's CPU build (no GPU) serves the packaged SmolLM2 copy that reasoner-packaged
#       converts into the model-cache volume, in float32 as `make check-vllm` checks it;
#       reasoner-vllm-cpu scores through it, agent-vllm-cpu writes ./runs/compose-vllm-cpu.
#
# Every reasoner listens on container port 8000 and is ready when GET /readyz answers 200.

x-reasoner-build: &reasoner-build
  context: .
  dockerfile: services/room_reasoner/Dockerfile

x-agent-build: &agent-build
  context: .
  dockerfile: services/nav_agent/Dockerfile

# Health check without curl (the slim image has none): urlopen raises on any non-2xx answer.
x-reasoner-healthcheck: &reasoner-healthcheck
  test:
    - CMD
    - python
    - -c
    - import urllib.request as u; u.urlopen('http://127.0.0.1:8000/readyz', timeout=3)
  interval: 10s
  timeout: 5s
  retries: 3
  # First start converts the packaged GGUF model into the cache volume (~30 s on 2 CPU cores)
  # or downloads a hub model; /readyz answers 503 until the model is loaded.
  start_period: 300s

services:
  reasoner:
    build: *reasoner-build
    image: hro/room-reasoner:0.1.0
    # --host 0.0.0.0: the CLI binds 127.0.0.1 by default, which inside a container is
    # reachable neither from the agent's container nor through the published port.
    command: ["hro-reasoner", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      # Read by room_reasoner.config.Settings.from_env (HRO_<FIELD>).
      - HRO_BACKEND=${HRO_BACKEND:-packaged}
      # Passed through only when set on the host: hf model id or folder (default gpt2).
      - HRO_MODEL
      - HRO_SCORING
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - model-cache:/home/hro/.cache
    healthcheck: *reasoner-healthcheck
    restart: unless-stopped

  agent:
    build: *agent-build
    image: hro/nav-agent:0.1.0
    # Writes into the ./runs bind mount as this uid:gid (default: the image's user, 1000).
    user: "${HRO_UID:-1000}:${HRO_GID:-1000}"
    command:
      - hro-eval
      - --houses
      - services/nav_agent/nav_agent/data/houses
      - --policy
      - hro
      - --out
      - /runs/compose-packaged
      - --reasoner-url
      - http://reasoner:8000
      - --workers
      - "2"
    depends_on:
      reasoner:
        condition: service_healthy
    volumes:
      - ./runs:/runs

  # ---- profile vllm: the LM served by vLLM on a GPU, scored through the openai backend ----
  vllm:
    profiles: ["vllm"]
    image: vllm/vllm-openai:v0.10.1.1
    entrypoint: ["python3", "-m", "vllm.entrypoints.openai.api_server"]
    command:
      - --model
      - ${HRO_VLLM_MODEL:-gpt2}
      - --served-model-name
      - ${HRO_VLLM_MODEL:-gpt2}
      - --host
      - 0.0.0.0
      - --port
      - "8001"
      - --max-model-len
      - "1024"
      - --gpu-memory-utilization
      - "0.30"
    volumes:
      - hf-cache:/root/.cache/huggingface
    healthcheck:
      test:
        - CMD
        - python3
        - -c
        - import urllib.request as u; u.urlopen('http://127.0.0.1:8001/health', timeout=3)
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 600s
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]

  reasoner-vllm:
    profiles: ["vllm"]
    build: *reasoner-build
    image: hro/room-reasoner:0.1.0
    # --host 0.0.0.0 for the same reason as in "reasoner".
    command: ["hro-reasoner", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      - HRO_BACKEND=openai
      - HRO_OPENAI_BASE_URL=http://vllm:8001
      # The served model name given to vLLM above.
      - HRO_MODEL=${HRO_VLLM_MODEL:-gpt2}
      - HRO_SCORING
    ports:
      - "127.0.0.1:8002:8000"
    depends_on:
      vllm:
        condition: service_healthy
    healthcheck: *reasoner-healthcheck
    restart: unless-stopped

  agent-vllm:
    profiles: ["vllm"]
    build: *agent-build
    image: hro/nav-agent:0.1.0
    user: "${HRO_UID:-1000}:${HRO_GID:-1000}"
    command:
      - hro-eval
      - --houses
      - services/nav_agent/nav_agent/data/houses
      - --policy
      - hro
      - --out
      - /runs/compose-vllm
      - --reasoner-url
      - http://reasoner-vllm:8000
      - --workers
      - "2"
    depends_on:
      reasoner-vllm:
        condition: service_healthy
    volumes:
      - ./runs:/runs

  # ---- profile vllm-cpu: the packaged SmolLM2 copy served by vLLM on the CPU ----
  # The packaged backend (whatever HRO_BACKEND says for "reasoner") converts the GGUF into
  # model-cache before it is healthy; it then stays up as a packaged reasoner inside the
  # compose network: the reference that `make check-vllm` compares the openai backend with.
  reasoner-packaged:
    profiles: ["vllm-cpu"]
    build: *reasoner-build
    image: hro/room-reasoner:0.1.0
    command:
      ["hro-reasoner", "serve", "--host", "0.0.0.0", "--port", "8000", "--backend", "packaged"]
    volumes:
      - model-cache:/home/hro/.cache
    healthcheck: *reasoner-healthcheck
    restart: unless-stopped

  vllm-cpu:
    profiles: ["vllm-cpu"]
    build:
      context: .
      dockerfile: services/vllm_cpu/Dockerfile
    image: hro/vllm-cpu:0.32.0
    # After the image's entrypoint (python -m vllm.entrypoints.openai.api_server). The model
    # is the packaged backend's converted copy in the model-cache volume (HRO_CACHE_DIR
    # /home/hro/.cache/hro of reasoner-packaged = /models/hro here); the flags after --port
    # are those of scripts/check_vllm.py (float32, eager, 512 tokens; tests/deploy compares).
    command:
      - --model
      - /models/hro/models/SmolLM2-135M-Instruct
      - --served-model-name
      - SmolLM2-135M-Instruct
      - --host
      - 0.0.0.0
      - --port
      - "8001"
      - --dtype
      - float32
      - --enforce-eager
      - --max-model-len
      - "512"
    environment:
      # KV cache in GiB (vLLM's CPU default is 4); 512-token prompts need far less.
      - VLLM_CPU_KVCACHE_SPACE=1
    volumes:
      - model-cache:/models:ro
    depends_on:
      reasoner-packaged:
        condition: service_healthy
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - import urllib.request as u; u.urlopen('http://127.0.0.1:8001/health', timeout=3)
      interval: 10s
      timeout: 5s
      retries: 3
      # The first start on 2 CPU cores took about 5 minutes (imports, weights, warm-up).
      start_period: 900s
    restart: unless-stopped

  reasoner-vllm-cpu:
    profiles: ["vllm-cpu"]
    build: *reasoner-build
    image: hro/room-reasoner:0.1.0
    command: ["hro-reasoner", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      - HRO_BACKEND=openai
      - HRO_OPENAI_BASE_URL=http://vllm-cpu:8001
      # The served model name given to vllm-cpu above.
      - HRO_MODEL=SmolLM2-135M-Instruct
      # A CPU engine scoring ~100 prompts can take longer than the 10 s default.
      - HRO_OPENAI_TIMEOUT_S=300
      - HRO_SCORING
    ports:
      - "127.0.0.1:8003:8000"
    depends_on:
      vllm-cpu:
        condition: service_healthy
    healthcheck: *reasoner-healthcheck
    restart: unless-stopped

  agent-vllm-cpu:
    profiles: ["vllm-cpu"]
    build: *agent-build
    image: hro/nav-agent:0.1.0
    user: "${HRO_UID:-1000}:${HRO_GID:-1000}"
    command:
      - hro-eval
      - --houses
      - services/nav_agent/nav_agent/data/houses
      - --policy
      - hro
      - --out
      - /runs/compose-vllm-cpu
      - --reasoner-url
      - http://reasoner-vllm-cpu:8000
      - --workers
      - "2"
    depends_on:
      reasoner-vllm-cpu:
        condition: service_healthy
    volumes:
      - ./runs:/runs

volumes:
  # Converted packaged model (HRO_CACHE_DIR) and Hugging Face downloads (HF_HOME).
  model-cache:
  hf-cache:
