# config/planner.yaml (0.4.3) with discount 0.7
/**:
  ros__parameters:
    core.search.discount: 0.7
