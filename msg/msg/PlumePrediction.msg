# The engine plume's steady state at one instant of a powered descent (the newest thrust, with
# the newest altitude and attitude before it), and the soil eroded so far. Published on
# /dust/plume (reliable, transient local, keep last 1) at the node's plume rate while thrust
# messages arrive. Added in version 5 of the contract (msg/README.md).
uint8 ENGINE_OFF=0
uint8 ERODING=1
uint8 NOT_ERODING=2
std_msgs/Header header                 # stamp: of the thrust message; frame_id: surface frame
uint8 state                            # ENGINE_OFF (thrust 0), ERODING, or NOT_ERODING (above the onset)
float64 nozzle_altitude_m              # height of the nozzle exit: the altitude plus the lander's reference height
float64 thrust_n                       # the body frame's force.z
geometry_msgs/Quaternion attitude      # body to surface frame, as used
float64 surface_force_n                # the wall pressure integrated over the surface
float64 stagnation_pressure_pa         # the peak wall pressure
float64 peak_shear_stress_pa
float64 erosion_rate_kg_per_s          # Metzger's 2024 law over the surface
float64 eroded_mass_kg                 # since the first answer: each answer's rate held until the next
float64 onset_altitude_m               # nozzle altitude below which this thrust and attitude erode; NaN if none from 0.1 m up
float64 ejecta_escaped_fraction        # share of the eroded mass that leaves the gas (the rest falls back inside it)
float64 ejecta_angle_median_deg        # launch angle above the horizon, mass-weighted; NaN without ejecta
float64 ejecta_angle_p90_deg
float64 ejecta_max_speed_mps
float64[] diameters_um                 # the soil's size classes (geometric means)
float64[] ejecta_speed_mps             # per diameter: median launch speed; NaN where none leaves the gas
float64[] ejecta_range_m               # per diameter: median distance from the point under the nozzle where it lands
float64 capture_radius_m               # the cloud below is counted within this distance of the point under the nozzle
float64[] height_band_edges_m
float64[] grains_per_height_band       # grains aloft per band in the steady state (one fewer than the edges)
