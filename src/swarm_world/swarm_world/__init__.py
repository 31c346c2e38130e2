"""swarm_world."""
