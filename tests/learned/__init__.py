"""Tests of learned."""
