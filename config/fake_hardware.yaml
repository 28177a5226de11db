fake_hardware:
  ros__parameters:
    publish_rate: 100.0        # [Hz] /joint_states rate
    cell_config: ''            # cell YAML (joints, limits, home); empty: config/cell.yaml
    limit_tolerance: 0.001     # relative margin over the velocity/acceleration limits
    start_tolerance: 0.001     # [rad] a point at time 0 may be this far from the current position
    eta_m: 7.7e+4              # [1/m^3] the twin strip's true material (Table 1 denim)
    friction_curvature: 0.0    # [1/m] the twin's internal friction kappa_f = M0/B; 0: ideal elastic
    strip_length: 1.0          # [m] the twin strip's length
    twin_samples: 400          # poses of the executed grasp path the twin is folded along
    grasp_tolerance: 0.002     # [m] the gripper holds the flat edge when this close
    speed_scale: 1.0           # pendant speed override 0..1 (0 pauses); settable while running
    # Strip camera (/strip_camera/points, PointCloud2 in the world frame): a
    # calibrated side camera's view of the twin's profile (paper Sect. 4.3).
    camera_enabled: true           # settable while running
    camera_rate: 20.0              # [Hz] frames per second
    camera_point_spacing: 0.005    # [m] arc length between resolved profile points
    camera_noise: 0.001            # [m] std of a point in the fold plane
    camera_dropout: 0.05           # probability that a point is lost
    camera_occlusion_radius: 0.05  # [m] hidden around the grasp point by the gripper
    camera_seed: 0                 # 0: new noise every start
