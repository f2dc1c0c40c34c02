"""Tests of the crud layer, one module per storage/crud module."""
