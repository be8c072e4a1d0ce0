std_msgs/Header header    # stamp: stamp of the input it answers; frame_id: surface frame
float64 time_s            # seconds after first lander-surface contact
float64[] bin_edges_m     # ascending, one more than counts; height of a grain's lowest point above the undisturbed surface
uint32[] counts           # levitated grains per band
