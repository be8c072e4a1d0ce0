# ROS parameters for the node (`--ros-args --params-file config/node_params.yaml`, and what
# launch/lunar_dust.launch.py passes). Each name is a key of config/node.yaml, nested keys as
# groups; a value here replaces the configuration's, and is checked as the file is. `/**`
# applies to every node; a section named after the node (lunar_dust_predictor, or its
# fully qualified name /lander_a/lunar_dust_predictor) to that one only.
/**:
  ros__parameters:
    use_sim_time: false          # true: judge and stamp by /clock (ros2 bag play --clock)
    max_rate_hz: 1.0             # predictions started per second at most
    thresholds:                  # re-predict when the touchdown changed by more than these
      speed_mps: 0.1
      angle_deg: 2.0
      attitude_deg: 2.0
    input:
      max_future_s: 0.5
      max_age_s: 5.0
