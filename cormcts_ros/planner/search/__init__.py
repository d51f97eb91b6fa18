"""The COR-MCTS tree search: tree nodes and backups, the planner, tree reuse across cycles."""
