folding_executor:
  ros__parameters:
    joint_state_timeout: 1.0   # [s] abort a fold when /joint_states is older
