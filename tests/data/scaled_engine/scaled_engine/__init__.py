"""Test plug-in engines for the verdict (tests/test_reports/test_verdict_injected.py)."""
