# lunar-dust ROS 2 node (`lunar-dust node --config config/node.yaml`). Every key is optional;
# these are the defaults except discovery_range.
predictor_config: paper_disc.yaml   # the landing configuration, relative to this file
# domain_id: 0                      # default: $ROS_DOMAIN_ID, else 0
# Discovery confined to this host. To reach the lander's network, set SUBNET here (or remove
# the key and export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET).
discovery_range: LOCALHOST
# The surface frame (docs/ros2-mcap.md#frames): right-handed, z up, x and y on the undisturbed
# surface, x the touchdown azimuth's 0 deg direction. Published headers carry this name, and
# inputs must be stamped in it (or in one of input.accepted_frames).
frame_id: surface
touchdown_model: constant           # or free_fall (needs /lander/altitude)
# Relative names resolve in the node's namespace (`--ros-args -r __ns:=/lander_a` gives
# /lander_a/lander/velocity, ...), so two nodes run side by side for two landers; a name starting
# with / is absolute. `--ros-args -r lander/velocity:=/gnc/vel` remaps one.
topics:
  velocity: lander/velocity         # geometry_msgs/msg/TwistStamped
  attitude: lander/attitude         # geometry_msgs/msg/QuaternionStamped
  altitude: lander/altitude         # sensor_msgs/msg/Range
  prediction: dust/prediction       # lunar_dust_msgs/msg/DustPrediction
  height_histogram: dust/height_histogram   # lunar_dust_msgs/msg/HeightHistogram
  status: dust/status               # lunar_dust_msgs/msg/PredictorStatus (refusals, runs, failures)
  diagnostics: /diagnostics         # diagnostic_msgs/msg/DiagnosticArray
  markers: dust/markers             # visualization_msgs/msg/MarkerArray (RViz, Foxglove 3-D)
  thrust: lander/thrust             # geometry_msgs/msg/WrenchStamped (body frame; plume path)
  plume: dust/plume                 # lunar_dust_msgs/msg/PlumePrediction (plume path)
  crater: dust/crater               # lunar_dust_msgs/msg/CraterPrediction (blown-bed path)
thresholds:                         # re-predict when the input changed by more than these
  speed_mps: 0.1
  angle_deg: 2.0
  attitude_deg: 2.0
max_rate_hz: 1.0                    # predictions started per second at most
input:
  max_future_s: 0.5
  max_age_s: 5.0
  quaternion_norm_tolerance: 0.01
  accepted_frames: []               # other names of the surface frame the inputs may carry
diagnostics:
  stale_after_s: 2.0                # inputs' status STALE after this long without input
# The ~/predict service's mapping onto DDS: `enhanced` for clients on rmw_fastrtps (ROS 2's
# default RMW) or rmw_connextdds, `cyclone` for clients on rmw_cyclonedds.
service_mapping: enhanced
# The prediction atlas built from predictor_config (docs/atlas.md): each due input is answered
# from it in milliseconds; the DEM then refines the latest touchdown when it is free.
atlas: ../data/atlas/paper_disc.atlas
refine_with_dem: true
# The plume path (docs/plume.md): each thrust message (the engine's force on the lander,
# force.z along the body's up axis, in plume_thrust_frame_id) is answered, at most
# plume_rate_hz times a second, with the plume's steady state at the newest altitude and
# attitude: erosion rate, eroded mass so far, onset altitude, ejecta angles and speeds, the
# cloud. The default has no plume path; this file gives it the Chang'e-4-like lander of the
# sample descents. The node flies fewer ejecta parcels than `lunar-dust plume` (launch sites
# and heights) so that it answers in tens of milliseconds.
plume_config: plume_change4.yaml
plume_rate_hz: 1.0
plume_thrust_frame_id: base_link
plume_launch_sites: 4
plume_launch_heights: 4
# The blown-bed path (docs/plume.md, "The plume on the DEM bed"): each DEM touchdown lands on
# the bed the descent so far has blown (plume_config's `bed` section), as if the engine were cut
# at the newest thrust, and its crater goes on topics.crater. A DEM run is then minutes longer
# (the blowing); atlas answers stay those of the un-blown bed.
plume_with_bed: false
