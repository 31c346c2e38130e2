"""swarm_robot."""
