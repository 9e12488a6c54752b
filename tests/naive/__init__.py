"""Slow, obviously-correct reference implementations the fast code is tested against."""
