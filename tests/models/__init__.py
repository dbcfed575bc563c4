"""Tests of anavi.models (their synthetic tables: tests/support/tables.py)."""
