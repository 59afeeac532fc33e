"""A stand-in for vLLM's OpenAI-compatible server, for the tests of scripts/check_vllm.py.

    python tests/reliability/scripts/fake_vllm.py [-m MODULE] --served-model-name NAME
        --port PORT [any other vLLM flag ...]

Takes vLLM's command line (unknown flags are ignored) and answers GET /health, GET /v1/models
and POST /v1/completions with echo + logprobs (word-level tokens whose log-probability
depends only on the text, so two instances give the same numbers). FAKE_VLLM_MODE changes
what it does: "hang" (starts a child process, never answers), "exit" (exits with code 1 at
once), "bfloat16" (serves, but logs dtype=torch.bfloat16). FAKE_VLLM_PIDS names a file
that gets its pid and its child's pid, for tests that check both are stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

# How long the "hang" mode's child process sleeps (s): longer than any test.
HANG_S = 600


def token_logprob(token: str) -> float:
    """Deterministic log-probability of a word-level token (a function of its characters)."""
    return -sum(0.013 * (ord(ch) % 23 + 1) for ch in token)


def choice(index: int, text: str) -> dict:
    spans = [(m.start(), m.end()) for m in re.finditer(r"\s*\S+", text)]
    lps = [None] + [token_logprob(text[s:e]) for s, e in spans[1:]]
    return {
        "index": index,
        "text": text,
        "logprobs": {"text_offset": [s for s, _ in spans], "token_logprobs": lps},
        "finish_reason": "length",
    }


def make_handler(served: str) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def _send(self, data: dict) -> None:
            payload = json.dumps(data).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def do_GET(self) -> None:
            if self.path == "/health":
                self._send({})
            elif self.path == "/v1/models":
                self._send({"data": [{"id": served}]})
            else:
                self.send_error(404)

        def do_POST(self) -> None:
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            if self.path != "/v1/completions" or body.get("model") != served:
                self.send_error(404)
                return
            self._send({"choices": [choice(i, t) for i, t in enumerate(body["prompt"])]})

        def log_message(self, *args: object) -> None:
            pass

    return Handler


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("-m", dest="module")
    ap.add_argument("--served-model-name", required=True)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--dtype", default="auto")
    args, _unknown = ap.parse_known_args()
    mode = os.environ.get("FAKE_VLLM_MODE", "serve")
    pids = os.environ.get("FAKE_VLLM_PIDS")
    if mode == "exit":
        print("fake vLLM: failing at start-up as asked", flush=True)
        return 1
    if mode == "hang":
        child = subprocess.Popen(["sleep", str(HANG_S)])
        if pids:
            with open(pids, "w") as fh:
                fh.write(f"{os.getpid()} {child.pid}\n")
        time.sleep(HANG_S)
        return 0
    dtype = "bfloat16" if mode == "bfloat16" else args.dtype
    print(f"INFO fake engine config: model={args.served_model_name}, dtype=torch.{dtype}, x=1")
    sys.stdout.flush()
    server = ThreadingHTTPServer((args.host, args.port), make_handler(args.served_model_name))
    server.serve_forever()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
