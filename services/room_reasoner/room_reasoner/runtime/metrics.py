"""Prometheus metrics of one service instance (own registry, so several apps can coexist)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest

# Latency buckets (seconds): from a cache hit (~0.1 ms) to a slow remote engine.
LATENCY_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10)
# Batch-size buckets: sentences per forward pass and requests per forward pass.
SENTENCE_BUCKETS = (1, 2, 4, 7, 14, 28, 56, 112, 224, 448, 896)
REQUEST_BUCKETS = (1, 2, 3, 4, 6, 8, 12, 16, 32, 64)
# Queue-wait buckets (seconds): from an idle queue to well past the default deadline (2 s).
WAIT_BUCKETS = (0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 1.5, 2, 3, 5, 10, 30)
# Reasons a job is shed (label values of hro_shed): refused at admission because the expected
# wait passes its deadline, refused because the queue is full, or answered 503 unscored
# because it was still waiting at its deadline.
SHED_REASONS = ("expected_wait", "queue_full", "deadline")


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        self.request_latency = Histogram(
            "hro_request_latency_seconds",
            "Request latency by endpoint",
            ["endpoint"],
            buckets=LATENCY_BUCKETS,
            registry=r,
        )
        self.requests = Counter(
            "hro_requests", "Requests by endpoint and status", ["endpoint", "status"], registry=r
        )
        self.forward_latency = Histogram(
            "hro_forward_latency_seconds",
            "Latency of one batched scoring call",
            buckets=LATENCY_BUCKETS,
            registry=r,
        )
        self.batch_sentences = Histogram(
            "hro_batch_sentences",
            "Sentences scored per batched call",
            buckets=SENTENCE_BUCKETS,
            registry=r,
        )
        self.batch_requests = Histogram(
            "hro_batch_requests",
            "Scoring jobs merged into one batched call",
            buckets=REQUEST_BUCKETS,
            registry=r,
        )
        self.cache_hits = Counter("hro_cache_hits", "Cache hits by cache", ["cache"], registry=r)
        self.cache_misses = Counter(
            "hro_cache_misses", "Cache misses by cache", ["cache"], registry=r
        )
        self.queue_rejections = Counter(
            "hro_queue_rejections", "Jobs refused because the queue was full", registry=r
        )
        self._add_admission_metrics()
        self.queue_depth = Gauge("hro_queue_depth", "Scoring jobs waiting", registry=r)
        self.ready = Gauge("hro_ready", "1 when the model is loaded and warmed", registry=r)

    def _add_admission_metrics(self) -> None:
        """Admission by expected wait (runtime.admission): sheds, queue wait, service rate."""
        r = self.registry
        self.shed = Counter(
            "hro_shed",
            "Scoring jobs shed, by reason (expected_wait, queue_full: 429; deadline: 503)",
            ["reason"],
            registry=r,
        )
        for reason in SHED_REASONS:  # exported as 0 from the start
            self.shed.labels(reason)
        self.queue_wait = Histogram(
            "hro_queue_wait_seconds",
            "Time a scoring job waited in the queue before its batch started",
            buckets=WAIT_BUCKETS,
            registry=r,
        )
        self.service_rate = Gauge(
            "hro_service_rate_sentences_per_second",
            "Running estimate (EWMA) of the sentences scored per second of backend time",
            registry=r,
        )
        self.expected_wait = Gauge(
            "hro_expected_wait_seconds",
            "Expected queue wait of the last job submitted (admission estimate)",
            registry=r,
        )

    def render(self) -> bytes:
        return generate_latest(self.registry)

    def count_lookup(self, cache: str, hit: bool) -> None:
        """Count one lookup of the named cache (domain.reasoner.LookupCounter)."""
        (self.cache_hits if hit else self.cache_misses).labels(cache).inc()
