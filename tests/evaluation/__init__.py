"""Tests of anavi.evaluation (their tiny project: tests/support/tables.py)."""
