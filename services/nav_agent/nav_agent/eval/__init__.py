"""Evaluation harness: run policies over episodes, record SR/SPL, summarise and plot.

Modules:
- ``records``: the per-episode record and the failure taxonomy.
- ``results_file``: crash-safe ``episodes.jsonl`` (append, fsync, tolerant reader, resume).
- ``summary``: ``summary.json`` / ``summary.md`` / ``per_category.png`` from records.
"""
