"""Tests of storage/: schema and migrations, crud, labels, the trajectory store, durability, concurrency."""
