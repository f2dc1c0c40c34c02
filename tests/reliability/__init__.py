"""Reliability and security tests: crashes, bad input, fuzzing, load, auth."""
