fake_hardware:
  ros__parameters:
    publish_rate: 100.0        # [Hz] /joint_states rate
