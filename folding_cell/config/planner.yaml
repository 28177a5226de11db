folding_planner:
  ros__parameters:
    default_method: bvp
