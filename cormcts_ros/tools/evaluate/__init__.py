"""Closed-loop evaluation: scenarios x planners x seeded episodes in a world -> result tables."""
