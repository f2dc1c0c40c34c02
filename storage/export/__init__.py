"""Exports of stored exploration data to formats other tools read: LeRobotDataset v3.0 (``lerobot``)."""
