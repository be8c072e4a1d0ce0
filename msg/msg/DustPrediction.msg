uint8 STATUS_OK=0
uint8 STATUS_REJECTED_INPUT=1
uint8 STATUS_FAILED=2
std_msgs/Header header                    # stamp: stamp of the newest input used; frame_id: surface frame
geometry_msgs/Vector3 touchdown_velocity  # m/s, surface frame, as used by the run
geometry_msgs/Quaternion attitude         # as used by the run
uint8 status
string message                            # why, when status is not OK
float64 max_height_m
float64 max_height_time_s
uint32 peak_levitated_count
float64 peak_time_s
float64 scale_height_m                    # H of the fit N(h) ~ exp(-h/H) at peak count
float64[] time_s                          # sample times of the three series below
uint32[] levitated_count
float64[] max_height_series_m
float64[] mean_vz_mps
HeightHistogram[] snapshots
