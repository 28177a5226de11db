fake_hardware:
  ros__parameters:
    publish_rate: 100.0        # [Hz] /joint_states rate
    cell_config: ''            # cell YAML (joints, limits, home); empty: config/cell.yaml
    limit_tolerance: 0.001     # relative margin over the velocity/acceleration limits
    start_tolerance: 0.001     # [rad] a point at time 0 may be this far from the current position
    eta_m: 7.7e+4              # [1/m^3] the twin strip's true material (Table 1 denim)
    strip_length: 1.0          # [m] the twin strip's length
    twin_samples: 400          # poses of the executed grasp path the twin is folded along
    grasp_tolerance: 0.002     # [m] the gripper holds the flat edge when this close
    speed_scale: 1.0           # pendant speed override 0..1 (0 pauses); settable while running
