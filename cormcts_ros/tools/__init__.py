"""Tools around the planner: evaluation in the worlds, benchmarks, soaks, bags, doc tables."""
