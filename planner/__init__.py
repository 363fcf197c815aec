"""Planning connected tile reconfigurations: workspace, configurations, moves, costs, bounds,
plans and their validator, and the planners (GLC, MWPMexpand, RRT*, exact)."""
