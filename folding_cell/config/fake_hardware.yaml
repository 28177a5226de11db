fake_hardware:
  ros__parameters:
    publish_rate: 100.0        # [Hz] /joint_states rate
    cell_config: ''            # cell YAML (joints, limits, home); empty: config/cell.yaml
    limit_tolerance: 0.001     # relative margin over the velocity/acceleration limits
    start_tolerance: 0.001     # [rad] a point at time 0 may be this far from the current position
