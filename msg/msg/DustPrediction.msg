# One dust prediction for one touchdown. Version 3 of the contract (msg/README.md lists what
# changed). The node publishes valid answers only (status STATUS_OK): refusals, runs started and
# failures go to PredictorStatus on their own topic; the other STATUS_* values stay defined.
uint8 STATUS_OK=0
uint8 STATUS_REJECTED_INPUT=1
uint8 STATUS_FAILED=2
uint8 STATUS_PREDICTING=3
uint8 SOURCE_DEM=0
uint8 SOURCE_ATLAS=1
std_msgs/Header header                    # stamp: stamp of the newest input used; frame_id: surface frame
geometry_msgs/Vector3 touchdown_velocity  # m/s, surface frame, as used by the run
geometry_msgs/Quaternion attitude         # as used by the run
uint8 status                              # STATUS_OK as the node publishes it
string message                            # a note (say, why the DEM answered)
float64 max_height_m                      # highest levitated grain at any time (one grain)
float64 max_height_time_s
uint32 peak_levitated_count
float64 peak_time_s
float64 scale_height_m                    # H of the fit N(h) ~ exp(-h/H) at peak count
float64[] time_s                          # sample times of the series below, s after first contact
uint32[] levitated_count
float64[] max_height_series_m
float64[] mean_vz_mps
HeightHistogram[] snapshots               # at the configured times, then at peak count (last)
uint32 grains_total                       # grains in the bed
float64 wall_time_s                       # input to answer, s
float64 cloud_top_at_peak_m               # 95 % of the levitated grains below it at peak count (the paper's figure)
float64[] cloud_top_series_m              # the same at each sample time
float64 flight_time_s                     # first levitated grain to the dust being back down, s
uint8 source                              # SOURCE_DEM: a DEM run; SOURCE_ATLAS: interpolated in the atlas
float64 max_height_m_stddev               # standard deviations (realization spread and interpolation
float64 peak_levitated_count_stddev       # error in quadrature) of an atlas answer; NaN for a DEM run
float64 scale_height_m_stddev             # (one realization: no spread measured)
float64 cloud_top_at_peak_m_stddev
