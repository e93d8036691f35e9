"""wmr_planner: occupancy-grid path planners (ACO, A*) and the PlanPath service node."""
