# Where the strip lies on the table, in the table frame (REP-103: x forward,
# z up). The strip's fold direction runs from its grasped edge to its fixed edge.

float64 x        # grasped edge midpoint, table frame [m]
float64 y        # grasped edge midpoint, table frame [m]
float64 yaw      # direction from the grasped edge to the fixed edge [rad]
float64 length   # strip length along the fold direction [m]
float64 width    # strip width across the fold direction [m]
