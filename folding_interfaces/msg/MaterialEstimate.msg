# A material estimate: the weight-to-stiffness ratio eta = rho_A * b * g / K of
# paper eq. (1) and the trajectory category it falls in. SI units throughout.

string method          # "free_fold" (from h_m) or "cantilever" (from overhang + angle)
float64 h_m            # measured folded height [m]; NaN for a cantilever estimate
float64 length         # strip length the model used [m]
float64 eta_m          # estimated weight-to-stiffness ratio [1/m^3]
float64 eta_m_min      # lower end of the range the measurement uncertainty allows [1/m^3]
float64 eta_m_max      # upper end of that range [1/m^3]
float64 bending_length # c = eta_m^(-1/3) [m]
string category        # name of the trajectory category (config/categories.yaml)
float64 eta_t          # eta of the category's trajectory, at its pliable end [1/m^3]
