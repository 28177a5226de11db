# What the strip did during a fold, as the (fake) hardware measured it.

builtin_interfaces/Time stamp
bool valid            # false when the strip could not be simulated or measured
string message
float64 eta_m         # the strip's true weight-to-stiffness ratio [1/m^3]
float64 displacement  # oriented distance grasped edge -> fixed edge at touch; negative = short [m]
