"""The `scripts/swarm` command: orchestration, analysis and tools around the swarm packages."""
