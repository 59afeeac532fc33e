"""How the reasoner runs: LM backends and prompt scoring, the LM room classifier, the
micro-batcher, caches, metrics and the service that loads and serves them."""
