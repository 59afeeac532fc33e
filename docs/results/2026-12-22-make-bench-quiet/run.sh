#!/bin/bash
# The speed table, from the repository root (run it on an otherwise idle machine).
set -e
uptime
make bench
uptime
