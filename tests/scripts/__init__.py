"""Tests of the reproducible experiment scripts."""
