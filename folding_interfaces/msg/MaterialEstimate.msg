# A material estimate: the weight-to-stiffness ratio eta = rho_A * b * g / K of
# paper eq. (1), its range, and the trajectory to fold it with. SI units throughout.

string method          # "free_fold" (from h_m) or "cantilever" (from overhang + angle)
float64 h_m            # measured folded height [m]; NaN for a cantilever estimate
float64 length         # strip length the model used [m]; the overhang for a cantilever estimate
float64 eta_m          # estimated weight-to-stiffness ratio [1/m^3]
float64 eta_m_min      # lower end of the range the measurement uncertainty allows [1/m^3]
float64 eta_m_max      # upper end of that range [1/m^3]
float64 bending_length # c = eta_m^(-1/3) [m]
string category        # name of the trajectory category (config/categories.yaml); empty: none covers eta_m
float64 eta_t          # eta of the trajectory to fold with [1/m^3]: the category's (at its pliable
                       # end), or the pliable end eta_m_max of the range when no category covers eta_m
float64 uncertainty          # free fold: the h_m uncertainty the range is for [m]; NaN for a cantilever estimate
float64 angle                # cantilever: the chord angle read [rad] (the overhang is length); NaN for a free fold
float64 angle_uncertainty    # cantilever: the angle's uncertainty [rad]; the range spans the box of readings
float64 overhang_uncertainty # cantilever: the overhang's uncertainty [m]
string note                  # empty when a category covers eta_m; else why none does
# With a fabric kind (free fold only; else empty and NaN): eta with the kind's published internal
# friction (the bending law with hysteresis). The category and eta_t above follow the elastic eta_m.
string friction_kind           # the fabric kind whose KES values were used
float64 friction_curvature     # its kappa_f = 2HB / (2B) [1/m]
float64 friction_curvature_min # the band of the kind's published samples [1/m] (one sample: kappa_f)
float64 friction_curvature_max
float64 eta_m_friction         # eta whose free fold with friction kappa_f has the height h_m [1/m^3]
float64 eta_m_friction_min     # at h_m + uncertainty and the band's low end [1/m^3]
float64 eta_m_friction_max     # at h_m - uncertainty and the band's high end [1/m^3]
string friction_source         # the published source of the kind's values, with its evidence
