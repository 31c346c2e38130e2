"""swarm_msgs_py."""
