material_estimator:
  ros__parameters:
    default_length: 1.0          # [m] strip length when a request gives 0
    default_uncertainty: 0.0005  # [m] h_m uncertainty when a request gives 0
    categories_file: ""          # empty: config/categories.yaml
    warm_up: true                # compute the h_m(eta) curve at start
