"""What ``alan bench`` measures; results are written up in docs/benchmarks.md."""
