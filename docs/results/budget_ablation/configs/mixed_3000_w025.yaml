search: {backup: mixed_return, mixed_max_weight: 0.25, node_budget: 3000}
