folding_planner:
  ros__parameters:
    default_method: bvp      # bvp | linear | circular, when a request leaves it empty
    planning_processes: 2    # processes planning new trajectories in parallel
    executor_threads: 64     # threads serving requests (cached ones never wait for new ones)
    library_dir: ""          # empty: ~/.cache/folding_cell/trajectories
    use_library: true        # answer from and add to the trajectory library
    request_queue_depth: 256 # requests queued before DDS drops any (services default to 10)
