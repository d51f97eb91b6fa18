"""Worlds the planner drives in: scenario files, the own closed-loop sim, the fake world, SUMO."""
