"""One module per API resource: runs, trajectories, labels, goals, reach, metrics, jobs, health, operators."""
