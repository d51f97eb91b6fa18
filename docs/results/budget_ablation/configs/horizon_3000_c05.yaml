search: {exploration_c: 0.5, node_budget: 3000}
