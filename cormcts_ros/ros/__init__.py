"""Everything that touches ROS: the nodes, the planning cycle, parameters, topics, process env."""
