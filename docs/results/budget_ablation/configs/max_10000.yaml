search: {backup: max_return, node_budget: 10000}
