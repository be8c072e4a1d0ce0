# The crater the engine's exhaust dug in the DEM bed before one touchdown, on the node's
# blown-bed path (plume_with_bed): the settled bed blown by the descent so far (every thrust
# instant the plume path took), as if the engine were cut at the newest one, then the touchdown.
# The touchdown on that bed is the DustPrediction of the same header; the same touchdown on the
# un-blown bed is summarised here. A DEM answer carries the series; an atlas answer (a blown-bed
# atlas's descent, cut at the same altitude) the headline figures with their spread. Published
# on /dust/crater (reliable, transient local, keep last 1). Added in version 6 of the contract
# (msg/README.md).
uint8 SOURCE_DEM=0
uint8 SOURCE_ATLAS=1
std_msgs/Header header                    # the DustPrediction's: stamp of the newest input used
geometry_msgs/Vector3 touchdown_velocity  # m/s, surface frame, as both touchdowns used
geometry_msgs/Quaternion attitude         # as both touchdowns used
uint8 source                              # SOURCE_DEM: blown in the DEM; SOURCE_ATLAS: interpolated in a blown-bed atlas
uint32 descent_instants                   # thrust instants of the descent so far
float64 cutoff_altitude_m                 # nozzle-exit altitude of the engine's cut: the newest powered instant's
float64 start_altitude_m                  # nozzle-exit altitude where the gas began to act on the bed
float64 contact_time_s                    # the footpads' contact, s on the descent's clock (0: its first instant)
float64 blown_time_s                      # how long the gas acted on the bed before contact
float64 contact_speed_mps                 # the footpads' speed at contact along the descent
float64 crater_depth_m                    # at contact: the lowering of the surface's deepest ring
float64 crater_centre_depth_m             # at contact: the lowering under the nozzle
float64 crater_radius_m                   # at contact: out to the first ring lowered by less than a quarter grain
float64 crater_depth_m_stddev             # an atlas answer's (realization spread and interpolation error in
float64 crater_radius_m_stddev            # quadrature); NaN for a DEM run
bool crater_reaches_edge                  # the crater reaches the bed's edge: its radius is a lower bound
float64 bed_width_m
uint32 grains_total                       # grains in the bed
uint32 grains_handed_off                  # grains the gas carried out of the DEM domain, flown on as tracers
float64 handoff_angle_median_deg          # their median launch angle where they left the gas; NaN if none
float64 handoff_speed_median_mps          # their median speed there; NaN if none
float64[] time_s                          # the bed's samples, on the descent's clock (empty from the atlas)
float64[] nozzle_altitude_m
float64[] crater_depth_series_m
float64[] crater_radius_series_m
uint32[] grains_handed_off_series         # handed off so far
float64[] ring_radius_m                   # mid-radii of the crater's rings about the point under the nozzle
float64[] crater_profile_m                # lowering of each ring at contact
uint32 peak_levitated_count_unblown       # the same touchdown on the un-blown bed
float64 max_height_m_unblown
float64 cloud_top_at_peak_m_unblown
float64 wall_time_s                       # the blowing and both touchdowns, s
