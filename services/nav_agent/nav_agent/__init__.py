"""HRO navigation agent, embedded ObjectNav simulator and evaluation harness."""
