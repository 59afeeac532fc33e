"""Scoring backends: prompts in, token log-likelihood sums out (`base.ScoringBackend`).

`hf` (transformers, torch), `packaged` (the offline SmolLM2 through `hf`), `openai` (a remote
vLLM-style engine over HTTP; no torch); `factory.build_backend` picks one from the Settings.
The modules are imported on use, so the remote backend never loads torch.
"""
