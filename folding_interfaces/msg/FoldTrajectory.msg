# A folding trajectory: the pose of the grasped edge in the fold plane at every
# sample. Fold plane: x along the strip, y up from the table, origin at the
# grasped edge's start position; the fixed edge lies at x = length, the fold line
# at x = length / 2. theta is the strip's tangent angle at the grasped edge
# (pi while the strip lies flat). SI units, angles in rad.

float64 eta_t           # weight-to-stiffness ratio the trajectory was planned for [1/m^3]
float64 length          # strip length [m]
string method           # "bvp" (material-aware), "linear" or "circular"
string model_version    # version of the strip model that produced it
bool from_cache         # true when the planner answered from its trajectory library
float64[] x             # grasped edge x per sample [m]
float64[] y             # grasped edge height per sample [m]
float64[] theta         # grasped edge angle per sample [rad]
string[] phase          # per sample: "forward", "backward_a" or "backward_b"
